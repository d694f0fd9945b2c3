//! `shadecut merge`: assembles crops rendered separately (on a farm) into one image.

use std::path::{Path, PathBuf};

use super::FilmError;
use super::exr::{ExrImage, read};

/// Reads the crops and places each in the full image. Every crop must have the same display
/// window and channels; every pixel must be covered exactly once.
pub fn merge(inputs: &[PathBuf]) -> Result<ExrImage, FilmError> {
    let mut crops = Vec::new();
    for p in inputs {
        crops.push((p.clone(), read(p)?));
    }
    let Some((first_path, first)) = crops.first() else { return Err(FilmError::Merge("no input files".into())) };
    let (w, h) = (first.width, first.height);
    let names: Vec<String> = first.channels.iter().map(|(n, _)| n.clone()).collect();
    let mut out: Vec<(String, Vec<f32>)> = names.iter().map(|n| (n.clone(), vec![0.0f32; w as usize * h as usize])).collect();
    let mut covered = vec![false; w as usize * h as usize];
    for (path, c) in &crops {
        if (c.width, c.height) != (w, h) {
            return Err(FilmError::invalid(path, format!("full image {}x{}, but {} is {}x{}", c.width, c.height, first_path.display(), w, h)));
        }
        let these: Vec<&String> = c.channels.iter().map(|(n, _)| n).collect();
        if these != names.iter().collect::<Vec<_>>() {
            return Err(FilmError::invalid(path, format!("its channels differ from those of {}", first_path.display())));
        }
        if c.window.x1 > w || c.window.y1 > h {
            return Err(FilmError::invalid(path, "the data window lies outside the image"));
        }
        let cw = c.window.width() as usize;
        for y in c.window.y0..c.window.y1 {
            for x in c.window.x0..c.window.x1 {
                let dst = y as usize * w as usize + x as usize;
                if covered[dst] {
                    return Err(FilmError::invalid(path, format!("pixel ({x}, {y}) is also in another crop")));
                }
                covered[dst] = true;
                let src = (y - c.window.y0) as usize * cw + (x - c.window.x0) as usize;
                for (k, (_, data)) in c.channels.iter().enumerate() {
                    out[k].1[dst] = data[src];
                }
            }
        }
    }
    if let Some(missing) = covered.iter().position(|c| !c) {
        return Err(FilmError::Merge(format!("pixel ({}, {}) is in none of the crops", missing % w as usize, missing / w as usize)));
    }
    Ok(ExrImage { width: w, height: h, window: super::Window::full(w, h), channels: out })
}

/// Writes a merged image as EXR (and an sRGB PNG preview of its beauty pass beside it).
pub fn write_merged(image: &ExrImage, out: &Path) -> Result<(), FilmError> {
    use glam::Vec3;
    let n = image.width as usize * image.height as usize;
    let rgb: Vec<Vec3> = image.rgb().unwrap_or_else(|| vec![Vec3::ZERO; n]);
    let mut film = super::Film::new(image.width, image.height, image.window, &[]);
    film.rgb = rgb;
    // Non-beauty channels go through unchanged, by name.
    let extra: Vec<(String, Vec<f32>)> = image.channels.iter().filter(|(n, _)| !matches!(n.as_str(), "R" | "G" | "B")).cloned().collect();
    super::exr::write_with_extra(out, &film, &extra)?;
    super::png::write_rgb(&out.with_extension("png"), image.width, image.height, &film.rgb)
}

//! OpenEXR output and input: linear float `R`, `G`, `B`, AOVs as `layer.C` channels, and the
//! crop convention of pbrt: the display window is the full image, the data window the crop.

use std::path::Path;

use exr::prelude::*;
use glam::Vec3;

use super::{Film, FilmError, Window};

/// Writes the film. Channels are sorted by name, as EXR requires.
pub fn write(path: &Path, film: &Film) -> std::result::Result<(), FilmError> {
    write_with_extra(path, film, &[])
}

/// Writes the film plus extra named channels (of the window's size).
pub fn write_with_extra(path: &Path, film: &Film, extra: &[(String, Vec<f32>)]) -> std::result::Result<(), FilmError> {
    let w = film.window;
    let mut channels = vec![
        AnyChannel::new("R", FlatSamples::F32(film.rgb.iter().map(|c| c.x).collect())),
        AnyChannel::new("G", FlatSamples::F32(film.rgb.iter().map(|c| c.y).collect())),
        AnyChannel::new("B", FlatSamples::F32(film.rgb.iter().map(|c| c.z).collect())),
    ];
    for (aov, chans) in &film.aovs {
        for (name, data) in aov.channels().iter().zip(chans) {
            channels.push(AnyChannel::new(*name, FlatSamples::F32(data.clone())));
        }
    }
    for (name, data) in extra {
        channels.push(AnyChannel::new(name.as_str(), FlatSamples::F32(data.clone())));
    }
    let channels = AnyChannels::sort(SmallVec::from_vec(channels));
    let attributes = LayerAttributes::default().with_position(Vec2(w.x0 as i32, w.y0 as i32));
    // Blocks are compressed in parallel; in increasing order they are also written in a fixed
    // order, so one image always gives the same bytes (with `Unspecified`, a block's place in
    // the file depended on which thread finished first).
    let encoding = Encoding { line_order: LineOrder::Increasing, ..Encoding::FAST_LOSSLESS };
    let layer = Layer::new((w.width() as usize, w.height() as usize), attributes, encoding, channels);
    let display = IntegerBounds::new(Vec2(0, 0), Vec2(film.width as usize, film.height as usize));
    let image = Image::from_layer(layer);
    let image = Image { attributes: ImageAttributes::new(display), ..image };
    crate::output::write_atomically(path, |w| image.write().to_buffered(w).map_err(std::io::Error::other)).map_err(|e| FilmError::io(path, "cannot write the EXR", e))
}

/// An EXR read back: its windows and every channel by name.
#[derive(Debug, Clone)]
pub struct ExrImage {
    pub width: u32,
    pub height: u32,
    pub window: Window,
    pub channels: Vec<(String, Vec<f32>)>,
}

impl ExrImage {
    pub fn channel(&self, name: &str) -> Option<&[f32]> {
        self.channels.iter().find(|(n, _)| n == name).map(|(_, d)| d.as_slice())
    }

    /// The beauty pass as RGB.
    pub fn rgb(&self) -> Option<Vec<Vec3>> {
        let (r, g, b) = (self.channel("R")?, self.channel("G")?, self.channel("B")?);
        Some(r.iter().zip(g).zip(b).map(|((r, g), b)| Vec3::new(*r, *g, *b)).collect())
    }
}

pub fn read(path: &Path) -> std::result::Result<ExrImage, FilmError> {
    let image = exr::prelude::read().no_deep_data().largest_resolution_level().all_channels().first_valid_layer().all_attributes().from_file(path).map_err(|e| FilmError::io(path, "cannot read the EXR", e))?;
    let disp = image.attributes.display_window;
    let layer = &image.layer_data;
    let pos = layer.attributes.layer_position;
    let (x0, y0) = (pos.0 - disp.position.0, pos.1 - disp.position.1);
    if x0 < 0 || y0 < 0 {
        return Err(FilmError::invalid(path, "the data window starts outside the display window"));
    }
    let window = Window { x0: x0 as u32, y0: y0 as u32, x1: x0 as u32 + layer.size.0 as u32, y1: y0 as u32 + layer.size.1 as u32 };
    let channels = layer.channel_data.list.iter().map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect())).collect();
    Ok(ExrImage { width: disp.size.0 as u32, height: disp.size.1 as u32, window, channels })
}

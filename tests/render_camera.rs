//! The camera and image conventions of ../shared/scenes/CORNELL.md, read back from the AOVs
//! of small renders: the red wall on the left, the green one on the right, row 0 at the top
//! (the ceiling), the field of view on the smaller image axis, and the albedo, normal,
//! position and depth AOVs themselves.

mod common;

use shadecut::render::film::exr::{ExrImage, read};

const TAN_HALF: f64 = 0.357143368;

fn render(name: &str, w: u32, h: u32) -> ExrImage {
    let dir = common::render_temp_dir(name);
    let scene = common::root().join("scenes/cornell-direct.toml").display().to_string();
    let (ws, hs) = (format!("render.width={w}"), format!("render.height={h}"));
    let (code, out, err) = common::run_shadecut_in(&dir, &["render", &scene, "--set", &ws, "--set", &hs, "--spp", "16", "--aov", "albedo,normal,position,depth", "-o", "o.exr", "-q"]);
    assert_eq!(code, 0, "{out}\n{err}");
    read(&dir.join("o.exr")).unwrap_or_else(|e| panic!("{e}"))
}

fn at(img: &ExrImage, ch: &str, x: u32, y: u32) -> f32 {
    img.channel(ch).unwrap_or_else(|| panic!("no channel {ch}"))[(y * img.width + x) as usize]
}

fn albedo(img: &ExrImage, x: u32, y: u32) -> [f32; 3] {
    [at(img, "albedo.R", x, y), at(img, "albedo.G", x, y), at(img, "albedo.B", x, y)]
}

fn close(a: [f32; 3], b: [f32; 3], tol: f32) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

const RED: [f32; 3] = [0.570068, 0.0430135, 0.0443706];
const GREEN: [f32; 3] = [0.105421, 0.37798, 0.076425];
const WHITE: [f32; 3] = [0.885809, 0.698859, 0.666422];

#[test]
fn cornell_box_orientation_and_aovs() {
    let img = render("cam-square", 32, 32);
    // Left and right walls in the middle row; the back wall in the middle.
    assert!(close(albedo(&img, 3, 16), RED, 1e-4), "left: {:?}", albedo(&img, 3, 16));
    assert!(close(albedo(&img, 28, 16), GREEN, 1e-4), "right: {:?}", albedo(&img, 28, 16));
    assert!(close(albedo(&img, 16, 8), WHITE, 1e-4), "back: {:?}", albedo(&img, 16, 8));
    // Row 0 is the top: the ceiling (y = 1, normal down); the last row the floor.
    assert!((at(&img, "position.Y", 16, 2) - 1.0).abs() < 1e-3, "top row: y = {}", at(&img, "position.Y", 16, 2));
    assert!((at(&img, "normal.Y", 16, 2) + 1.0).abs() < 1e-4);
    assert!((at(&img, "position.Y", 10, 29) + 1.0).abs() < 1e-3, "bottom row: y = {}", at(&img, "position.Y", 10, 29));
    assert!((at(&img, "normal.Y", 10, 29) - 1.0).abs() < 1e-4);
    // Normals face the viewer: the red wall's is +x, the back wall's +z.
    assert!((at(&img, "normal.X", 3, 16) - 1.0).abs() < 1e-4);
    assert!((at(&img, "normal.Z", 16, 8) - 1.0).abs() < 1e-4);
    // Depth is the distance to the position along the ray: camera at (0, 0, 3.9).
    for &(x, y) in &[(16u32, 8u32), (3, 16), (16, 2)] {
        let p = [at(&img, "position.X", x, y), at(&img, "position.Y", x, y), at(&img, "position.Z", x, y)];
        let d = (p[0] * p[0] + p[1] * p[1] + (p[2] - 3.9) * (p[2] - 3.9)).sqrt();
        // The averages over the pixel of a plane's depth and position agree to second order.
        assert!((at(&img, "Z", x, y) - d).abs() < 5e-3, "pixel ({x}, {y}): depth {} vs |p - camera| {d}", at(&img, "Z", x, y));
    }
}

/// The edge of the red wall against the back wall (x = -1 at z = -1, 4.9 from the camera)
/// lies at film u = 0.5 - (1 / 4.9) / (2 tan_x): with the field of view on the smaller
/// axis, tan_x = tan_half for a square image and twice that for a 2:1 image. Left of the
/// wall's open front end the rays leave the box.
#[test]
fn field_of_view_is_on_the_smaller_axis() {
    for (name, w, h) in [("cam-wide", 64u32, 32u32), ("cam-square2", 32, 32), ("cam-tall", 32, 64)] {
        let img = render(name, w, h);
        let tan_x = TAN_HALF * (w as f64 / w.min(h) as f64);
        let u = 0.5 - (1.0 / 4.9) / (2.0 * tan_x);
        let edge = u * w as f64;
        // The wall's open front end (x = -1 at z = 1, 2.9 from the camera).
        let front = (0.5 - (1.0 / 2.9) / (2.0 * tan_x)) * w as f64;
        let row = h / 2 - 1;
        if w > h {
            // The wide image sees past the open box on the left: no hit, infinite depth.
            assert!(at(&img, "Z", 0, row).is_infinite(), "{name}: depth {} at the left edge", at(&img, "Z", 0, row));
            assert_eq!(albedo(&img, 0, row), [0.0; 3]);
        }
        // Whole pixels clearly left of the edge are the red wall (x = -1); clearly right of
        // it, up to the image centre, the back wall (z = -1) or the tall box in front of it.
        for x in 0..w / 2 {
            let (px, pz) = (at(&img, "position.X", x, row), at(&img, "position.Z", x, row));
            if (x as f64 + 1.0) < front - 0.5 {
                assert!(at(&img, "Z", x, row).is_infinite(), "{name}: pixel {x} (the box begins at {front:.2}) hits something");
            } else if x as f64 > front + 0.5 && (x as f64 + 1.0) < edge - 0.5 {
                assert!((px + 1.0).abs() < 1e-3, "{name}: pixel {x} (wall from {front:.2} to {edge:.2}) is at x = {px}, not on the red wall");
            } else if (x as f64) > edge + 0.5 {
                assert!(px > -0.999, "{name}: pixel {x} (edge at {edge:.2}) is still on the red wall");
                assert!(pz < 0.2, "{name}: pixel {x}: z = {pz}");
            }
        }
    }
}

//! Converts the Stanford bunny of the npm package `bunny` (1.0.1, Mikola Lysenko, licence
//! "Public Domain"; the data is from the Stanford 3D Scanning Repository) into
//! `scenes/meshes/bunny.obj`, with per-vertex normals.
//!
//! The package holds the mesh as JavaScript (`index.js`: `exports.positions=[[x,y,z],...]`
//! and `exports.cells=[[a,b,c],...]`, 0-based triangle indices). Run once; the OBJ is
//! committed, so nothing needs npm to build or render:
//!
//! ```text
//! cd /tmp && npm pack bunny && tar xzf bunny-1.0.1.tgz      # gives /tmp/package/index.js
//! cargo run --release --example make_bunny -- /tmp/package/index.js scenes/meshes/bunny.obj
//! ```
//!
//! What the conversion does:
//! - positions are written as they are in the package (the text of each number survives the
//!   round trip through f64; the source has 6 decimals);
//! - vertices no face uses are dropped and the indices renumbered (1-based in the OBJ);
//! - degenerate faces (zero area or a repeated index) are dropped;
//! - the normal of a vertex is the sum of the unnormalised face normals (cross products,
//!   whose length is twice the face area) of the faces around it, i.e. the area-weighted
//!   average, normalised; written with 6 decimals;
//! - the winding is checked: the signed volume must be positive (counter-clockwise seen
//!   from outside, which is the renderer's front side); if it is not, every face is flipped;
//! - no texture coordinates (the scan has no sensible parameterisation).

use std::fmt::Write as _;
use std::path::Path;

fn array_after<'a>(text: &'a str, key: &str) -> Result<&'a str, String> {
    let start = text.find(key).ok_or_else(|| format!("`{key}` not found in the input"))? + key.len();
    let rest = &text[start..];
    // The array runs to its matching `]` (statements may or may not end with `;`).
    let mut depth = 0usize;
    for (k, ch) in rest.char_indices() {
        match ch {
            '[' => depth += 1,
            ']' if depth > 0 => {
                depth -= 1;
                if depth == 0 {
                    return Ok(&rest[..=k]);
                }
            }
            _ => {}
        }
    }
    Err(format!("the array after `{key}` is not closed"))
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// A float with 6 decimals, without a negative zero.
fn f6(x: f64) -> String {
    let s = format!("{x:.6}");
    if s == "-0.000000" { "0.000000".into() } else { s }
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (input, output) = match args.as_slice() {
        [i, o] => (i.clone(), o.clone()),
        [i] => (i.clone(), "scenes/meshes/bunny.obj".to_string()),
        _ => return Err("usage: make_bunny PATH/TO/bunny/index.js [OUTPUT.obj]".into()),
    };
    let text = std::fs::read_to_string(&input).map_err(|e| format!("{input}: {e}"))?;
    let positions: Vec<[f64; 3]> = serde_json::from_str(array_after(&text, "exports.positions=")?).map_err(|e| format!("{input}: positions: {e}"))?;
    let cells: Vec<[usize; 3]> = serde_json::from_str(array_after(&text, "exports.cells=")?).map_err(|e| format!("{input}: cells: {e}"))?;
    let n = positions.len();
    if let Some(c) = cells.iter().find(|c| c.iter().any(|&i| i >= n)) {
        return Err(format!("{input}: face {c:?} refers to a vertex beyond the {n} given"));
    }

    // Drop degenerate faces.
    let mut faces: Vec<[usize; 3]> = Vec::with_capacity(cells.len());
    let mut dropped = 0;
    for &[a, b, c] in &cells {
        let area2 = cross(sub(positions[b], positions[a]), sub(positions[c], positions[a]));
        if a == b || b == c || a == c || dot(area2, area2) == 0.0 {
            dropped += 1;
            continue;
        }
        faces.push([a, b, c]);
    }

    // Orientation: the signed volume of a closed-ish surface, outward when positive.
    let volume: f64 = faces.iter().map(|&[a, b, c]| dot(positions[a], cross(positions[b], positions[c])) / 6.0).sum();
    let flipped = volume < 0.0;
    if flipped {
        for f in &mut faces {
            f.swap(1, 2);
        }
    }

    // Renumber the used vertices in their original order.
    let mut used = vec![false; n];
    for f in &faces {
        for &i in f {
            used[i] = true;
        }
    }
    let mut new_index = vec![usize::MAX; n];
    let mut kept = Vec::new();
    for i in 0..n {
        if used[i] {
            new_index[i] = kept.len();
            kept.push(i);
        }
    }

    // Area-weighted vertex normals.
    let mut normals = vec![[0.0f64; 3]; n];
    for &[a, b, c] in &faces {
        let fnrm = cross(sub(positions[b], positions[a]), sub(positions[c], positions[a]));
        for i in [a, b, c] {
            for k in 0..3 {
                normals[i][k] += fnrm[k];
            }
        }
    }

    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for &i in &kept {
        for k in 0..3 {
            lo[k] = lo[k].min(positions[i][k]);
            hi[k] = hi[k].max(positions[i][k]);
        }
    }

    let mut out = String::new();
    let _ = writeln!(out, "# The Stanford bunny (Stanford 3D Scanning Repository, http://graphics.stanford.edu/data/3Dscanrep/),");
    let _ = writeln!(out, "# from the npm package `bunny` 1.0.1 by Mikola Lysenko (licence: \"Public Domain\").");
    let _ = writeln!(out, "# Converted by examples/make_bunny.rs: positions as given, area-weighted vertex normals,");
    let _ = writeln!(out, "# no texture coordinates. {} vertices, {} triangles; y up, base at y = {:.3};", kept.len(), faces.len(), lo[1]);
    let _ = writeln!(out, "# bounds [{:.3}, {:.3}, {:.3}] .. [{:.3}, {:.3}, {:.3}].", lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]);
    for &i in &kept {
        let p = positions[i];
        let _ = writeln!(out, "v {} {} {}", p[0], p[1], p[2]);
    }
    for &i in &kept {
        let m = normals[i];
        let len = dot(m, m).sqrt();
        let m = if len > 0.0 { [m[0] / len, m[1] / len, m[2] / len] } else { [0.0, 1.0, 0.0] };
        let _ = writeln!(out, "vn {} {} {}", f6(m[0]), f6(m[1]), f6(m[2]));
    }
    for f in &faces {
        let [a, b, c] = f.map(|i| new_index[i] + 1);
        let _ = writeln!(out, "f {a}//{a} {b}//{b} {c}//{c}");
    }
    if let Some(dir) = Path::new(&output).parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::write(&output, &out).map_err(|e| format!("{output}: {e}"))?;
    println!(
        "wrote {output}: {} vertices ({} unused dropped), {} triangles ({dropped} degenerate dropped), signed volume {volume:.3}{}, {} bytes",
        kept.len(),
        n - kept.len(),
        faces.len(),
        if flipped { " (faces flipped)" } else { "" },
        out.len()
    );
    Ok(())
}

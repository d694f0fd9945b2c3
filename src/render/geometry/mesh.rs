//! Reading OBJ meshes (tobj), with every failure an error naming the file.

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};

use super::Mesh;

/// An OBJ file that cannot be a mesh: `PATH: message`.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", .path.display())]
pub struct MeshError {
    pub path: PathBuf,
    pub message: String,
}

/// Loads every model of an OBJ file into one mesh (triangulated, single index). Normals and
/// texture coordinates are kept when every vertex has them.
pub fn load_obj(path: &Path) -> Result<Mesh, MeshError> {
    let fail = |message: String| MeshError { path: path.to_path_buf(), message };
    let meta = std::fs::metadata(path).map_err(|e| fail(format!("cannot read the mesh: {e}")))?;
    if !meta.is_file() {
        return Err(fail("not a regular file".into()));
    }
    let (models, _materials) = tobj::load_obj(path, &tobj::GPU_LOAD_OPTIONS).map_err(|e| fail(format!("malformed OBJ: {e}")))?;
    let mut mesh = Mesh::default();
    let mut all_normals = true;
    let mut all_uvs = true;
    for model in &models {
        let m = &model.mesh;
        let n = m.positions.len() / 3;
        all_normals &= m.normals.len() == 3 * n;
        all_uvs &= m.texcoords.len() == 2 * n;
    }
    for model in &models {
        let m = &model.mesh;
        let base = mesh.positions.len() as u32;
        let n = m.positions.len() / 3;
        for i in 0..n {
            let p = Vec3::new(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]);
            if !p.is_finite() {
                return Err(fail(format!("model `{}`: vertex {} is not finite", model.name, i + 1)));
            }
            mesh.positions.push(p);
            if all_normals {
                mesh.normals.push(Vec3::new(m.normals[3 * i], m.normals[3 * i + 1], m.normals[3 * i + 2]).normalize_or_zero());
            }
            if all_uvs {
                mesh.uvs.push(Vec2::new(m.texcoords[2 * i], m.texcoords[2 * i + 1]));
            }
        }
        if m.indices.len() % 3 != 0 {
            return Err(fail(format!("model `{}`: the face list is not made of triangles", model.name)));
        }
        for t in m.indices.chunks_exact(3) {
            if t.iter().any(|&i| i as usize >= n) {
                return Err(fail(format!("model `{}`: a face refers to a vertex that does not exist", model.name)));
            }
            mesh.indices.push([base + t[0], base + t[1], base + t[2]]);
        }
    }
    if mesh.indices.is_empty() {
        return Err(fail("the OBJ file has no faces".into()));
    }
    Ok(mesh)
}

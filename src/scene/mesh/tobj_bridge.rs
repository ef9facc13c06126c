//! Pass 2 of OBJ loading: tobj reads the scan's sanitised copy, and its output is checked
//! against what the scan recorded (corner count, face arities, index ranges) before anything
//! indexes with it. `Geometry` is tobj's result flattened into one set of arrays.

use std::path::Path;

use glam::{Vec2, Vec3};

use super::NONE;
use super::scan::{HAS_VN, HAS_VT, Scan};
use crate::scene::InputError;

/// One face corner after tobj: indices into `Geometry`'s arrays (`NONE` where absent).
#[derive(Clone, Copy, Debug)]
pub(super) struct Corner {
    pub(super) p: u32,
    pub(super) t: u32,
    pub(super) n: u32,
}

/// Every model tobj returned, concatenated in file order, so corners index one set of arrays.
pub(super) struct Geometry {
    pub(super) positions: Vec<Vec3>,
    pub(super) texcoords: Vec<Vec2>,
    /// Unit normals as given; `Vec3::ZERO` where the file's normal cannot be normalised.
    pub(super) normals: Vec<Vec3>,
    pub(super) corners: Vec<Corner>,
}

/// The sanitised text through tobj, and tobj's answer checked against the scan: a mismatch is an
/// error rather than an out-of-range index later.
pub(super) fn read_with_tobj(scan: &Scan, file: &Path) -> Result<Geometry, InputError> {
    // tobj's optional features add fields; the struct update keeps this compiling if another
    // crate in the build turns them on.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // Materials come from the scene file: a missing or broken .mtl must not fail the model
    // (the sanitised text has no `mtllib` lines, so this is only a safeguard).
    let (models, _materials) = tobj::load_obj_buf(&mut scan.clean.as_bytes(), &options, |_| Ok(Default::default()))
        .map_err(|e| InputError::new(file, format!("OBJ reader failed after validation: {e}")))?;

    let mismatch = || InputError::new(file, "internal error: the OBJ reader's faces do not match the validated file");
    let mut g = Geometry {
        positions: Vec::new(),
        texcoords: Vec::new(),
        normals: Vec::new(),
        corners: Vec::with_capacity(scan.corner_flags.len()),
    };
    for model in &models {
        let m = &model.mesh;
        let corners = m.indices.len();
        if (!m.texcoord_indices.is_empty() && m.texcoord_indices.len() != corners)
            || (!m.normal_indices.is_empty() && m.normal_indices.len() != corners)
        {
            return Err(mismatch());
        }
        let base = |len: usize| u32::try_from(len).map_err(|_| mismatch());
        let (p0, t0, n0) = (base(g.positions.len())?, base(g.texcoords.len())?, base(g.normals.len())?);
        g.positions.extend(m.positions.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])));
        g.texcoords.extend(m.texcoords.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])));
        g.normals.extend(m.normals.chunks_exact(3).map(|c| {
            // Scaled first, so that huge or tiny (but finite) normals still normalise.
            let v = Vec3::new(c[0], c[1], c[2]);
            (v / v.abs().max_element()).try_normalize().unwrap_or(Vec3::ZERO)
        }));
        for k in 0..corners {
            let flags = *scan.corner_flags.get(g.corners.len()).ok_or_else(mismatch)?;
            let p = m.indices.get(k).ok_or_else(mismatch)?.saturating_add(p0);
            let t = match m.texcoord_indices.get(k) {
                Some(&t) if flags & HAS_VT != 0 => t.saturating_add(t0),
                _ => NONE,
            };
            let n = match m.normal_indices.get(k) {
                Some(&n) if flags & HAS_VN != 0 => n.saturating_add(n0),
                _ => NONE,
            };
            g.corners.push(Corner { p, t, n });
        }
        let arities_ok = if m.face_arities.is_empty() {
            corners % 3 == 0
        } else {
            m.face_arities.iter().map(|&a| a as usize).sum::<usize>() == corners
        };
        if !arities_ok {
            return Err(mismatch());
        }
    }
    let bad_index = g.corners.iter().any(|c| {
        c.p as usize >= g.positions.len()
            || (c.t != NONE && c.t as usize >= g.texcoords.len())
            || (c.n != NONE && c.n as usize >= g.normals.len())
    });
    if g.corners.len() != scan.corner_flags.len() || bad_index {
        return Err(mismatch());
    }
    Ok(g)
}

//! Mesh chunks: a planar mesh (a floor, a wall) split into spatially compact runs of its index
//! buffer, each with its box, so that the opaque pass can draw each part with the least shadow
//! code its fragments need (`receivers.rs`): a floor is mostly far from any shadow, but as one
//! draw it pays for the filter everywhere. Only planar meshes are split: a plane cannot shadow
//! itself, so a part of it away from every other caster needs no lookup at all, while any other
//! surface may shadow itself and gains nothing from being split.

use glam::{Vec2, Vec3};

use super::bounds::Aabb;
use crate::scene::Mesh;

/// Triangles per chunk at least (the plane primitive's 2 × 32² triangles make 1024 chunks, one
/// square each).
pub const CHUNK_TRIANGLES: usize = 2;
/// Chunks per mesh at most: larger meshes get larger chunks, so the draws stay few.
pub const MAX_CHUNKS: usize = 1024;
/// Positions within this share of the mesh's box diagonal of its plane count as on it.
const PLANAR_TOLERANCE: f32 = 1e-5;

/// One run of a chunked mesh's index buffer and the box of its vertices (mesh space).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chunk {
    pub first_index: u32,
    pub index_count: u32,
    pub bounds: Aabb,
}

/// A planar mesh's triangles reordered chunk by chunk, the chunks, and the tree of cuts that
/// made them (`regions[0]` the whole mesh).
#[derive(Clone, Debug, PartialEq)]
pub struct MeshChunks {
    pub indices: Vec<u32>,
    pub chunks: Vec<Chunk>,
    pub regions: Vec<Region>,
}

/// A node of the cut tree: the chunks `chunks.0 .. chunks.1` (contiguous in the index buffer),
/// its two halves (`children`, indices into the regions; `None` for a chunk), and where its
/// triangles tile a rectangle of four of their vertices, that rectangle's two triangles
/// (`outline`): a region whose chunks all take one shader tier is drawn as those two triangles,
/// so its inner edges, whose pixel blocks the rasteriser shades twice, are not drawn at all.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    pub chunks: (usize, usize),
    pub children: Option<(usize, usize)>,
    pub outline: Option<[u32; 6]>,
}

/// Above this many triangles a mesh's regions get no outline (each costs a pass over its
/// triangles; the plane primitive has 512): runs of chunks are drawn instead.
const MAX_OUTLINED_TRIANGLES: usize = 1 << 20;

/// One draw of a chunked mesh: chunks `chunks.0 .. chunks.1` in one shader tier `tier`, drawn
/// as their run of the index buffer, or with `region` as that region's outline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece<T> {
    pub chunks: (usize, usize),
    pub tier: T,
    pub region: Option<usize>,
}

/// The fewest draws, region by region, that give each chunk its tier (`tiers`, one per chunk):
/// a region whose chunks agree is one draw (its outline where it has one), else its halves are
/// decided apart; neighbouring runs of one tier are joined. Without regions, runs of one tier.
pub fn pieces<T: Copy + PartialEq>(regions: &[Region], tiers: &[T]) -> Vec<Piece<T>> {
    fn push<T: Copy + PartialEq>(p: Piece<T>, out: &mut Vec<Piece<T>>) {
        match out.last_mut() {
            Some(last)
                if last.region.is_none()
                    && p.region.is_none()
                    && last.tier == p.tier
                    && last.chunks.1 == p.chunks.0 =>
            {
                last.chunks.1 = p.chunks.1;
            }
            _ => out.push(p),
        }
    }
    let mut out: Vec<Piece<T>> = Vec::new();
    if regions.is_empty() {
        for (k, &tier) in tiers.iter().enumerate() {
            push(Piece { chunks: (k, k + 1), tier, region: None }, &mut out);
        }
        return out;
    }
    let mut stack = vec![0usize];
    while let Some(r) = stack.pop() {
        let Some(region) = regions.get(r) else { continue };
        let (a, b) = region.chunks;
        let Some(&tier) = tiers.get(a) else { continue };
        let uniform = tiers.get(a..b).is_some_and(|t| t.iter().all(|&x| x == tier));
        match (uniform, region.children) {
            (false, Some((left, right))) => {
                // Right first: the stack pops the left half next, so pieces keep chunk order.
                stack.push(right);
                stack.push(left);
            }
            (true, _) => {
                let outlined = region.outline.is_some() && b - a > 1;
                push(Piece { chunks: (a, b), tier, region: outlined.then_some(r) }, &mut out);
            }
            (false, None) => {
                for (k, &t) in tiers.iter().enumerate().take(b).skip(a) {
                    push(Piece { chunks: (k, k + 1), tier: t, region: None }, &mut out);
                }
            }
        }
    }
    out
}

/// The plane (unit normal n, offset d: n·p = d, mesh space) that every vertex of `mesh` lies on,
/// if there is one: the area-weighted normal of its triangles, within `PLANAR_TOLERANCE`.
pub fn plane_of(mesh: &Mesh) -> Option<(Vec3, f32)> {
    let p = &mesh.positions;
    let mut sum = Vec3::ZERO;
    for t in mesh.indices.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| p.get(i as usize).copied().unwrap_or(Vec3::ZERO));
        sum += (b - a).cross(c - a);
    }
    let n = sum.try_normalize()?;
    let bounds = p.iter().fold(Aabb::EMPTY, |b, &q| b.union(Aabb::new(q, q)));
    let tolerance = PLANAR_TOLERANCE * (bounds.hi - bounds.lo).length().max(1e-30);
    let d = n.dot(p.get(mesh.indices[0] as usize).copied()?);
    p.iter().all(|q| (n.dot(*q) - d).abs() <= tolerance).then_some((n, d))
}

/// Two triangles (indices into the mesh's vertices) covering exactly what a planar mesh covers,
/// where its triangles tile the rectangle of four of its vertices: the plane primitive's grid as
/// the one square it was, which the shadow passes draw instead (a depth-only pass shades whole
/// pixel blocks along every edge, and a plane's depth is the same plane either way). `None`
/// for any other mesh.
/// `plane`: the mesh's, from `plane_of`.
pub fn outline(mesh: &Mesh, (n, _): (Vec3, f32)) -> Option<[u32; 6]> {
    rectangle(&mesh.positions, &mesh.indices, n)
}

/// The two triangles covering exactly what `indices` (triangles into `p`, on a plane of normal
/// `n`) cover, where they tile the rectangle of four of their vertices (`outline`'s test).
fn rectangle(p: &[Vec3], indices: &[u32], n: Vec3) -> Option<[u32; 6]> {
    // The rectangle's sides run along one of the first triangle's edges (a grid cell's diagonal
    // may come first).
    let t = indices.get(..3)?;
    (0..3).find_map(|k| rectangle_along(p, indices, n, (t[k], t[(k + 1) % 3])))
}

/// `rectangle` with its sides along the edge `edge` (two vertex indices).
fn rectangle_along(p: &[Vec3], indices: &[u32], n: Vec3, edge: (u32, u32)) -> Option<[u32; 6]> {
    let at = |i: u32| p.get(i as usize).copied();
    let u = (at(edge.1)? - at(edge.0)?).try_normalize()?;
    let v = n.cross(u);
    let (mut lo, mut hi) = (glam::Vec2::splat(f32::MAX), glam::Vec2::splat(f32::MIN));
    for &i in indices {
        let q = at(i)?;
        let w = glam::Vec2::new(q.dot(u), q.dot(v));
        lo = lo.min(w);
        hi = hi.max(w);
    }
    let side = hi - lo;
    let tolerance = PLANAR_TOLERANCE * side.length().max(1e-30);
    let corner = |c: glam::Vec2| {
        indices.iter().copied().find(|&i| {
            at(i).is_some_and(|q| (glam::Vec2::new(q.dot(u), q.dot(v)) - c).abs().max_element() <= tolerance)
        })
    };
    // Counter-clockwise about n (u × v = n), as the mesh's own triangles wind.
    let [c0, c1, c2, c3] = [lo, glam::Vec2::new(hi.x, lo.y), hi, glam::Vec2::new(lo.x, hi.y)].map(corner);
    let area: f32 = indices
        .chunks_exact(3)
        .map(|t| {
            let [x, y, z] = [t[0], t[1], t[2]].map(|i| p[i as usize]);
            (y - x).cross(z - x).dot(n) * 0.5
        })
        .sum();
    let rectangle = side.x * side.y;
    if !area.is_finite() || (area - rectangle).abs() > 1e-4 * rectangle {
        return None;
    }
    let [c0, c1, c2, c3] = [c0?, c1?, c2?, c3?];
    Some([c0, c1, c2, c0, c2, c3])
}

/// A planar mesh (`plane`: its plane, from `plane_of`) with at least two chunks' worth of
/// triangles, split by recursive median cuts of its triangle centres along the longest axis;
/// `None` for any other mesh.
pub fn chunk(mesh: &Mesh, plane: Option<(Vec3, f32)>) -> Option<MeshChunks> {
    let triangles = mesh.indices.len() / 3;
    if triangles < 2 * CHUNK_TRIANGLES || plane.is_none() {
        return None;
    }
    let leaf = CHUNK_TRIANGLES.max(triangles.div_ceil(MAX_CHUNKS));
    let centre = |t: u32| {
        let i = 3 * t as usize;
        (0..3).map(|k| mesh.positions[mesh.indices[i + k] as usize]).sum::<Vec3>() / 3.0
    };
    let mut order: Vec<u32> = (0..triangles as u32).collect();
    let mut leaves = Vec::new();
    let mut regions = Vec::new();
    split(&mut order, 0, leaf, &centre, (&mut leaves, &mut regions));
    let mut indices = Vec::with_capacity(mesh.indices.len());
    let mut chunks = Vec::with_capacity(leaves.len());
    for (start, end) in leaves {
        let first_index = indices.len() as u32;
        let mut bounds = Aabb::EMPTY;
        for &t in &order[start..end] {
            for k in 0..3 {
                let v = mesh.indices[3 * t as usize + k];
                let q = mesh.positions[v as usize];
                bounds = bounds.union(Aabb::new(q, q));
                indices.push(v);
            }
        }
        chunks.push(Chunk { first_index, index_count: indices.len() as u32 - first_index, bounds });
    }
    if triangles <= MAX_OUTLINED_TRIANGLES
        && let Some((n, _)) = plane
    {
        for r in regions.iter_mut().filter(|r| r.children.is_some()) {
            let (a, b) = (chunks[r.chunks.0].first_index as usize, chunks[r.chunks.1 - 1]);
            let end = (b.first_index + b.index_count) as usize;
            r.outline = rectangle(&mesh.positions, &indices[a..end], n);
        }
        overlap_bounds(&mut chunks, &regions, &mesh.positions);
    }
    Some(MeshChunks { indices, chunks, regions })
}

/// How far a region's outline reaches past its inner edges, as a share of its shorter side.
/// An outline's long edges meet its neighbours' finer triangles in T-junctions: a neighbour's
/// vertex on the outline's edge is on it in the world, but its projection and the rasteriser's
/// snapping (1/256 of a pixel on lavapipe) may put it a hair off, and a sample in that sliver is
/// covered by neither draw (the directional scene at 96×54 showed the sky through the floor, once
/// the plane primitive's grid went from 16² to 32²). Reaching past the edge covers the sliver;
/// the overlap is the same plane with the same material, and every tier's shader gives the full
/// shader's colour there (the chunks' boxes grow by as much, `overlap_bounds`), so whichever draw
/// a sample keeps, its colour is the same. A region 5 pixels wide on screen still overlaps by
/// 0.02 pixels, five times the snapping.
pub const OUTLINE_OVERLAP: f32 = 1.0 / 256.0;

/// A region outline's four corners in order round it (`outline`: `[c0, c1, c2, c0, c2, c3]`, as
/// `rectangle` gives).
pub fn corners(outline: [u32; 6]) -> [u32; 4] {
    [outline[0], outline[1], outline[2], outline[5]]
}

/// How far a region's outline reaches past an inner edge: `OUTLINE_OVERLAP` of its shorter side
/// (`p`: its corners' positions, as `corners` orders them).
fn overlap_reach(p: &[Vec3; 4]) -> f32 {
    OUTLINE_OVERLAP * (p[1] - p[0]).length().min((p[3] - p[0]).length())
}

/// A region outline's four corners (position, uv) pushed past each of its edges that is inside
/// the mesh by `OUTLINE_OVERLAP` of its shorter side (`outline`: `[c0, c1, c2, c0, c2, c3]`, as
/// `rectangle` gives); edges on the mesh's own outline (`whole`, the mesh's rectangle) stay, so
/// the mesh covers what it covered. `None` where the mesh has no rectangle (no edge is known
/// to be inside: the outline is drawn as it is) or no edge is inside.
pub fn overlapped(mesh: &Mesh, outline: [u32; 6], whole: Option<[u32; 6]>) -> Option<[(Vec3, Vec2); 4]> {
    let whole = whole?;
    let at = |i: u32| mesh.positions.get(i as usize).copied();
    let uv = |i: u32| mesh.uvs.get(i as usize).copied().unwrap_or(Vec2::ZERO);
    let c = corners(outline);
    let p = [at(c[0])?, at(c[1])?, at(c[2])?, at(c[3])?];
    let [w0, w1, w2, w3] = corners(whole);
    let w = [at(w0)?, at(w1)?, at(w2)?, at(w3)?];
    let size = (w[2] - w[0]).length().max(1e-30);
    let tolerance = PLANAR_TOLERANCE * size;
    // On a side of the mesh's rectangle: both ends on the line through one of its sides.
    let on_line = |q: Vec3, a: Vec3, b: Vec3| {
        let d = (b - a).normalize_or_zero();
        let r = q - a;
        (r - r.dot(d) * d).length() <= tolerance
    };
    let outer = |a: Vec3, b: Vec3| (0..4).any(|k| on_line(a, w[k], w[(k + 1) % 4]) && on_line(b, w[k], w[(k + 1) % 4]));
    let (su, sv) = ((p[1] - p[0]).length(), (p[3] - p[0]).length());
    let (eu, ev) = ((p[1] - p[0]) / su.max(1e-30), (p[3] - p[0]) / sv.max(1e-30));
    let delta = overlap_reach(&p);
    // Sides c0c1 (out: −v), c1c2 (+u), c2c3 (+v), c3c0 (−u): how far each moves.
    let moves = [0, 1, 2, 3].map(|k| if outer(p[k], p[(k + 1) % 4]) { 0.0 } else { delta });
    if moves.iter().all(|&m| m == 0.0) {
        return None;
    }
    // Each corner moves along u and v by its two sides' moves.
    let steps = [(-moves[3], -moves[0]), (moves[1], -moves[0]), (moves[1], moves[2]), (-moves[3], moves[2])];
    let (duv_u, duv_v) = ((uv(c[1]) - uv(c[0])) / su.max(1e-30), (uv(c[3]) - uv(c[0])) / sv.max(1e-30));
    Some([0, 1, 2, 3].map(|k| {
        let (a, b) = steps[k];
        (p[k] + a * eu + b * ev, uv(c[k]) + a * duv_u + b * duv_v)
    }))
}

/// Each chunk's box grown by the most any outlined region over it may reach past its edges
/// (`overlapped`: `OUTLINE_OVERLAP` of the region's shorter side), so the tiers, decided from
/// the boxes, hold wherever a region's outline reaches.
fn overlap_bounds(chunks: &mut [Chunk], regions: &[Region], positions: &[Vec3]) {
    let at = |i: u32| positions.get(i as usize).copied().unwrap_or(Vec3::ZERO);
    let mut reach = vec![0.0f32; chunks.len()];
    // The root is the whole mesh: it has no inner edge.
    for r in regions.iter().skip(1) {
        if let Some(o) = r.outline {
            let d = overlap_reach(&corners(o).map(at));
            for x in reach.iter_mut().take(r.chunks.1).skip(r.chunks.0) {
                *x = x.max(d);
            }
        }
    }
    for (c, d) in chunks.iter_mut().zip(reach) {
        // A corner moves by the reach along both of its sides: up to √2 times it along one axis
        // of the mesh where the grid is turned in its plane.
        let d = d * std::f32::consts::SQRT_2;
        if d > 0.0 && !c.bounds.is_empty() {
            c.bounds = Aabb::new(c.bounds.lo - Vec3::splat(d), c.bounds.hi + Vec3::splat(d));
        }
    }
}

/// Cut `order[..]` (triangles, starting at `offset` in the whole order) at the median of its
/// centres along their longest axis until a part holds at most `leaf`, appending the parts
/// (triangle ranges) and the tree of cuts (each region's chunks; outlines are found later).
/// Returns the region made for `order`.
fn split(
    order: &mut [u32],
    offset: usize,
    leaf: usize,
    centre: &dyn Fn(u32) -> Vec3,
    (out, regions): (&mut Vec<(usize, usize)>, &mut Vec<Region>),
) -> usize {
    let r = regions.len();
    let first = out.len();
    regions.push(Region { chunks: (first, first), children: None, outline: None });
    if order.len() <= leaf {
        out.push((offset, offset + order.len()));
        regions[r].chunks.1 = out.len();
        return r;
    }
    let bounds = order.iter().fold(Aabb::EMPTY, |b, &t| {
        let c = centre(t);
        b.union(Aabb::new(c, c))
    });
    let extent = bounds.hi - bounds.lo;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    // Whole leaves on the left, so chunks come out of equal size where the count allows.
    let half = (order.len() / 2).div_ceil(leaf) * leaf;
    let half = half.clamp(1, order.len() - 1);
    order.select_nth_unstable_by(half, |&a, &b| centre(a)[axis].total_cmp(&centre(b)[axis]).then(a.cmp(&b)));
    let (left, right) = order.split_at_mut(half);
    let l = split(left, offset, leaf, centre, (&mut *out, &mut *regions));
    let rr = split(right, offset + half, leaf, centre, (&mut *out, &mut *regions));
    regions[r].children = Some((l, rr));
    regions[r].chunks.1 = out.len();
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::primitives::{Primitive, build};

    // If this fails, a region's outline leaves T-junction slivers uncovered (an inner edge that
    // does not reach past itself), moves the mesh's own outline (the floor would grow), stretches
    // its texture (a moved corner's uv off the plane's mapping), or reaches past a chunk's grown
    // box (a tier decided short of where it is drawn).
    #[test]
    fn outlines_reach_past_inner_edges_only() {
        let plane = build(Primitive::Plane);
        let p = plane_of(&plane);
        let c = chunk(&plane, p).expect("chunked");
        let whole = p.and_then(|p| outline(&plane, p));
        assert!(whole.is_some(), "the plane primitive tiles its square");
        let (mut inner, mut edge) = (0, 0);
        for r in c.regions.iter().filter(|r| r.outline.is_some()) {
            let o = r.outline.expect("outline");
            let at = corners(o).map(|i| plane.positions[i as usize]);
            let (lo, hi) = at.iter().fold((Vec3::MAX, Vec3::MIN), |(a, b), &q| (a.min(q), b.max(q)));
            let side = (hi - lo).x.min((hi - lo).z);
            let Some(moved) = overlapped(&plane, o, whole) else {
                // Only the whole plane has no inner edge.
                assert!((hi - lo).x >= 1.0 - 1e-6 && (hi - lo).z >= 1.0 - 1e-6, "{r:?}");
                continue;
            };
            let (mlo, mhi) = moved.iter().fold((Vec3::MAX, Vec3::MIN), |(a, b), q| (a.min(q.0), b.max(q.0)));
            for axis in [0, 2] {
                for (was, now, out) in [(lo[axis], mlo[axis], -1.0), (hi[axis], mhi[axis], 1.0)] {
                    let on_border = (was.abs() - 0.5).abs() < 1e-6;
                    let expected = if on_border { was } else { was + out * OUTLINE_OVERLAP * side };
                    assert!((now - expected).abs() < 1e-6, "{r:?}: axis {axis}, {was} → {now}, expected {expected}");
                    if on_border { edge += 1 } else { inner += 1 }
                }
            }
            for (q, uv) in moved {
                assert!(
                    q.y.abs() < 1e-6 && (uv - Vec2::new(q.x + 0.5, q.z + 0.5)).abs().max_element() < 1e-6,
                    "{q} {uv}"
                );
                // A corner is within one of the region's chunks' grown boxes.
                let inside = (r.chunks.0..r.chunks.1).any(|k| {
                    let b = c.chunks[k].bounds;
                    (q - q.clamp(b.lo, b.hi)).abs().max_element() < 1e-6
                });
                assert!(inside, "{r:?}: corner {q} outside its chunks' boxes");
            }
        }
        assert!(inner > 0 && edge > 0, "inner {inner}, border {edge}");
    }

    // If this fails, a chunked mesh lost, duplicated or re-wound a triangle (the floor would show
    // holes or doubled pixels), or a chunk's box misses one of its vertices (its shadow tier could
    // be decided for the wrong place).
    #[test]
    fn chunks_keep_every_triangle_and_bound_their_vertices() {
        let plane = build(Primitive::Plane);
        let chunks = chunk(&plane, plane_of(&plane)).expect("the plane primitive is planar and large enough");
        assert_eq!(chunks.chunks.len(), plane.triangle_count() / CHUNK_TRIANGLES);
        let key = |t: &[u32]| {
            let k = t.iter().position(|v| v == t.iter().min().unwrap()).unwrap();
            [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
        };
        let mut before: Vec<[u32; 3]> = plane.indices.chunks_exact(3).map(key).collect();
        let mut after: Vec<[u32; 3]> = chunks.indices.chunks_exact(3).map(key).collect();
        before.sort();
        after.sort();
        assert_eq!(before, after);
        let mut next = 0;
        for c in &chunks.chunks {
            assert_eq!(c.first_index, next);
            next += c.index_count;
            for &v in &chunks.indices[c.first_index as usize..next as usize] {
                let p = plane.positions[v as usize];
                assert!(p.cmpge(c.bounds.lo).all() && p.cmple(c.bounds.hi).all());
            }
            // Compact: one square of the grid, grown by the most a region's outline reaches past
            // it (the largest regions below the root are half the plane).
            let side = c.bounds.hi - c.bounds.lo;
            let cell = 1.0 / crate::scene::primitives::PLANE_CELLS as f32;
            let grown = 2.0 * std::f32::consts::SQRT_2 * OUTLINE_OVERLAP * 0.5;
            assert!(side.x <= cell + grown + 1e-6 && side.z <= cell + grown + 1e-6, "chunk {side:?}");
        }
        assert_eq!(next as usize, plane.indices.len());
    }

    // If this fails, the shadow passes draw a floor that is not the floor: the outline of the
    // plane primitive is not its square (area, winding, corners), or a mesh that does not tile
    // a rectangle gets one.
    #[test]
    fn the_planes_outline_is_its_square() {
        let plane = build(Primitive::Plane);
        let o = outline(&plane, plane_of(&plane).unwrap()).expect("the plane tiles its square");
        let corner = |k: usize| plane.positions[o[k] as usize];
        for t in [0, 3] {
            let [a, b, c] = [corner(t), corner(t + 1), corner(t + 2)];
            assert!(((b - a).cross(c - a).y * 0.5 - 0.5).abs() < 1e-6, "triangle {t}: area or winding");
        }
        for k in 0..6 {
            let q = corner(k);
            assert!(q.x.abs() == 0.5 && q.z.abs() == 0.5, "{q:?}");
        }
        let mut holed = plane.clone();
        holed.indices.truncate(holed.indices.len() - 3);
        assert!(outline(&holed, plane_of(&holed).unwrap()).is_none());
    }

    // If this fails, a region of the cut tree drawn as its outline covers more or less than its
    // chunks (the floor would show holes or doubled pixels where one tier's region meets
    // another's), or is wound the other way (culled where the floor is seen from below).
    #[test]
    fn each_regions_outline_covers_exactly_its_chunks() {
        let plane = build(Primitive::Plane);
        let c = chunk(&plane, plane_of(&plane)).expect("chunked");
        assert_eq!(c.regions[0].chunks, (0, c.chunks.len()));
        let area = |t: &[u32]| {
            let [a, b, d] = [t[0], t[1], t[2]].map(|i| plane.positions[i as usize]);
            (b - a).cross(d - a).y * 0.5
        };
        let mut outlined = 0;
        for r in &c.regions {
            let (first, last) = (c.chunks[r.chunks.0].first_index as usize, c.chunks[r.chunks.1 - 1]);
            let triangles = &c.indices[first..(last.first_index + last.index_count) as usize];
            let inside: f32 = triangles.chunks_exact(3).map(area).sum();
            if let Some((left, right)) = r.children {
                assert_eq!(
                    (c.regions[left].chunks.0, c.regions[left].chunks.1),
                    (r.chunks.0, c.regions[right].chunks.0)
                );
                assert_eq!(c.regions[right].chunks.1, r.chunks.1);
            }
            let Some(o) = r.outline else { continue };
            outlined += 1;
            let (a, b) = (area(&o[..3]), area(&o[3..]));
            assert!(a > 0.0 && b > 0.0, "{o:?}: wound the other way");
            assert!((a + b - inside).abs() <= 1e-5 * inside, "{o:?}: {} against {inside}", a + b);
            let bounds = c.chunks[r.chunks.0..r.chunks.1].iter().fold(Aabb::EMPTY, |b, k| b.union(k.bounds));
            for v in o {
                let q = plane.positions[v as usize];
                assert!(q.cmpge(bounds.lo).all() && q.cmple(bounds.hi).all(), "{q:?} outside {bounds:?}");
            }
        }
        // Every region of more than one chunk of the grid is a rectangle of cells.
        assert_eq!(outlined, c.regions.iter().filter(|r| r.children.is_some()).count());
    }

    // If this fails, a chunk is drawn with another chunk's shader tier, twice, or not at all, or
    // a floor whose chunks all agree is not one draw.
    #[test]
    fn pieces_give_every_chunk_its_tier_once() {
        let plane = build(Primitive::Plane);
        let c = chunk(&plane, plane_of(&plane)).expect("chunked");
        let n = c.chunks.len();
        let cases: Vec<Vec<u8>> = vec![
            vec![0; n],
            (0..n).map(|k| (k % 3) as u8).collect(),
            (0..n).map(|k| u8::from((n * 100 / 256..n * 140 / 256).contains(&k))).collect(),
            (0..n).map(|k| ((k * 7919) % 5 == 0) as u8 * 2).collect(),
        ];
        for tiers in &cases {
            for regions in [&c.regions[..], &[]] {
                let pieces = pieces(regions, tiers);
                let mut next = 0;
                for p in &pieces {
                    assert_eq!(p.chunks.0, next, "{pieces:?}");
                    assert!(tiers[p.chunks.0..p.chunks.1].iter().all(|&t| t == p.tier));
                    if let Some(r) = p.region {
                        assert_eq!(regions[r].chunks, p.chunks);
                        assert!(regions[r].outline.is_some());
                    }
                    next = p.chunks.1;
                }
                assert_eq!(next, n);
            }
        }
        let one = pieces(&c.regions, &cases[0]);
        assert_eq!(one, vec![Piece { chunks: (0, n), tier: 0, region: Some(0) }]);
        // A block of shadowed chunks (a sixth of the plane) takes a few outlined regions, not its
        // chunks' edges.
        let block = pieces(&c.regions, &cases[2]);
        assert!(block.len() <= 12 && block.iter().filter(|p| p.region.is_some()).count() >= 4, "{block:?}");
    }

    // If this fails, a curved or closed mesh is taken for a plane (it would be drawn without
    // the shadow it casts on itself) or a plane is missed.
    #[test]
    fn only_planar_meshes_are_planes() {
        let (n, d) = plane_of(&build(Primitive::Plane)).expect("planar");
        assert!((n - Vec3::Y).length() < 1e-6 && d.abs() < 1e-6);
        for p in [Primitive::Cube, Primitive::Tetrahedron, Primitive::Sphere { segments: 16, rings: 8 }] {
            assert!(plane_of(&build(p)).is_none(), "{p:?}");
            assert!(chunk(&build(p), plane_of(&build(p))).is_none(), "{p:?}");
        }
        let mut bent = build(Primitive::Plane);
        bent.positions[0].y = 0.01;
        assert!(plane_of(&bent).is_none());
        assert!(plane_of(&Mesh::default()).is_none());
    }
}

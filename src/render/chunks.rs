//! Mesh chunks: a planar mesh (a floor, a wall) split into spatially compact runs of its index
//! buffer, each with its box, so that the opaque pass can draw each part with the least shadow
//! code its fragments need (`receivers.rs`): a floor is mostly far from any shadow, but as one
//! draw it pays for the filter everywhere. Only planar meshes are split: a plane cannot shadow
//! itself, so a part of it away from every other caster needs no lookup at all, while any other
//! surface may shadow itself and gains nothing from being split.

use glam::Vec3;

use super::bounds::Aabb;
use crate::scene::Mesh;

/// Triangles per chunk at least (the plane primitive's 2 × 16² triangles make 256 chunks, one
/// square each).
pub const CHUNK_TRIANGLES: usize = 2;
/// Chunks per mesh at most: larger meshes get larger chunks, so the draws stay few.
pub const MAX_CHUNKS: usize = 256;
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
    }
    Some(MeshChunks { indices, chunks, regions })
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
            // Compact: one square of the grid.
            let side = c.bounds.hi - c.bounds.lo;
            let cell = 1.0 / crate::scene::primitives::PLANE_CELLS as f32;
            assert!(side.x <= cell + 1e-6 && side.z <= cell + 1e-6, "chunk {side:?}");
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
            (0..n).map(|k| u8::from((100..140).contains(&k))).collect(),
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
        // A block of 40 shadowed chunks takes a few outlined regions, not 40 chunks' edges.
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

//! Geometry of a decoded frame: per-vertex normals, bounds, the edge list for the wireframe.

use glam::Vec3;

/// Area-weighted vertex normals: each triangle adds its (unnormalised) face normal to its three
/// vertices. Vertices in no triangle, or only in degenerate ones, get +Z.
pub fn vertex_normals(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut acc = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| i as usize);
        if a >= positions.len() || b >= positions.len() || c >= positions.len() {
            continue;
        }
        let (pa, pb, pc) = (Vec3::from(positions[a]), Vec3::from(positions[b]), Vec3::from(positions[c]));
        let n = (pb - pa).cross(pc - pa);
        acc[a] += n;
        acc[b] += n;
        acc[c] += n;
    }
    acc.into_iter().map(|n| n.try_normalize().unwrap_or(Vec3::Z).to_array()).collect()
}

/// Axis-aligned bounds of the points; `None` for no points.
pub fn bounds(positions: &[[f32; 3]]) -> Option<(Vec3, Vec3)> {
    let mut it = positions.iter().map(|&p| Vec3::from(p));
    let first = it.next()?;
    Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
}

/// Centre and radius of the sphere around the bounding box.
pub fn bounding_sphere(positions: &[[f32; 3]]) -> Option<(Vec3, f32)> {
    let (lo, hi) = bounds(positions)?;
    Some(((lo + hi) * 0.5, ((hi - lo) * 0.5).length()))
}

/// Every undirected edge of the triangles once, as index pairs (smaller index first), sorted.
pub fn unique_edges(triangles: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut e: Vec<[u32; 2]> = triangles
        .iter()
        .flat_map(|t| [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]])
        .filter(|[a, b]| a != b)
        .map(|[a, b]| [a.min(b), a.max(b)])
        .collect();
    e.sort_unstable();
    e.dedup();
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_square_has_z_normals_and_four_plus_one_edges() {
        let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let t = [[0, 1, 2], [0, 2, 3]];
        for n in vertex_normals(&p, &t) {
            assert!((Vec3::from(n) - Vec3::Z).length() < 1e-6, "{n:?}");
        }
        // Reversed winding flips them.
        let flipped = vertex_normals(&p, &[[0, 2, 1], [0, 3, 2]]);
        assert!((Vec3::from(flipped[0]) + Vec3::Z).length() < 1e-6);
        assert_eq!(unique_edges(&t), vec![[0, 1], [0, 2], [0, 3], [1, 2], [2, 3]]);
    }

    #[test]
    fn normals_follow_the_geometry_each_frame() {
        // A tetrahedron corner: the normal at the apex of three faces points away from the centre.
        let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let t = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let n = vertex_normals(&p, &t);
        let apex = Vec3::from(n[0]);
        assert!((apex - Vec3::splat(-1.0).normalize()).length() < 1e-5, "{apex:?}");
        for v in &n {
            assert!((Vec3::from(*v).length() - 1.0).abs() < 1e-5);
        }
        // Move vertex 3 and the normals change with it.
        let mut q = p;
        q[3] = [0.5, 0.5, 1.0];
        assert_ne!(vertex_normals(&q, &t)[1], n[1]);
    }

    #[test]
    fn isolated_and_degenerate_vertices_get_a_default() {
        let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [5.0, 5.0, 5.0]];
        let n = vertex_normals(&p, &[[0, 1, 2], [0, 1, 9]]);
        assert_eq!(n, vec![[0.0, 0.0, 1.0]; 4]);
    }

    #[test]
    fn bounds_and_sphere() {
        assert!(bounds(&[]).is_none());
        let p = [[-1.0, 0.0, 2.0], [3.0, 2.0, 2.0], [1.0, -2.0, 4.0]];
        let (lo, hi) = bounds(&p).unwrap();
        assert_eq!(lo, Vec3::new(-1.0, -2.0, 2.0));
        assert_eq!(hi, Vec3::new(3.0, 2.0, 4.0));
        let (c, r) = bounding_sphere(&p).unwrap();
        assert_eq!(c, Vec3::new(1.0, 0.0, 3.0));
        assert!((r - 3.0).abs() < 1e-6);
    }
}

//! The triangle BVH the GPU renderer traverses: a binned SAH build over a mesh's triangles into
//! a flat node array in the CPU BVH's layout (box, then `first` and `count`; a leaf when
//! `count > 0`, else children `first` and `first + 1`).
//!
//! Built here rather than copied from `lobes-render`, whose BVH is private to its geometry
//! module; the GPU only needs the node array and the triangle order.

use glam::Vec3;

/// One node, as the shader reads it: eight 32-bit words.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Node {
    pub min: Vec3,
    pub first: u32,
    pub max: Vec3,
    pub count: u32,
}

/// Leaves hold at most this many triangles (a split is forced above it).
const MAX_LEAF: usize = 4;
/// Centroid bins per axis for the SAH.
const BINS: usize = 12;
/// Deepest level the shader's traversal stack allows: the build splits at the median below
/// `SAH_DEPTH`, which bounds the depth by `SAH_DEPTH + log2(count)`.
pub const STACK: usize = 64;
const SAH_DEPTH: u32 = 24;

/// The nodes and the triangle order (slot `s` of the leaves holds triangle `order[s]`) of the
/// triangles with corners `tris`.
pub fn build(tris: &[[Vec3; 3]]) -> (Vec<Node>, Vec<u32>) {
    let lo: Vec<Vec3> = tris.iter().map(|t| t[0].min(t[1]).min(t[2])).collect();
    let hi: Vec<Vec3> = tris.iter().map(|t| t[0].max(t[1]).max(t[2])).collect();
    let centre: Vec<Vec3> = lo.iter().zip(&hi).map(|(a, b)| 0.5 * (*a + *b)).collect();
    let mut order: Vec<u32> = (0..tris.len() as u32).collect();
    let empty = Node { min: Vec3::ZERO, first: 0, max: Vec3::ZERO, count: 0 };
    let mut nodes = vec![empty];
    // (node, start, end, depth)
    let mut tasks = vec![(0usize, 0usize, tris.len(), 0u32)];
    while let Some((node, start, end, depth)) = tasks.pop() {
        let range = &mut order[start..end];
        let (mut bmin, mut bmax) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        let (mut cmin, mut cmax) = (bmin, bmax);
        for &i in range.iter() {
            bmin = bmin.min(lo[i as usize]);
            bmax = bmax.max(hi[i as usize]);
            cmin = cmin.min(centre[i as usize]);
            cmax = cmax.max(centre[i as usize]);
        }
        nodes[node].min = bmin;
        nodes[node].max = bmax;
        let n = range.len();
        let extent = cmax - cmin;
        let axis = extent.max_position();
        let split = if n <= 1 || extent[axis] <= 0.0 && n <= MAX_LEAF {
            None
        } else if extent[axis] <= 0.0 || depth >= SAH_DEPTH {
            Some(median(range, &centre, axis))
        } else {
            sah(range, &lo, &hi, &centre, cmin, extent).or_else(|| (n > MAX_LEAF).then(|| median(range, &centre, axis)))
        };
        match split {
            None => {
                nodes[node].first = start as u32;
                nodes[node].count = n as u32;
            }
            Some(mid) => {
                let left = nodes.len();
                nodes.push(empty);
                nodes.push(empty);
                nodes[node].first = left as u32;
                nodes[node].count = 0;
                tasks.push((left + 1, start + mid, end, depth + 1));
                tasks.push((left, start, start + mid, depth + 1));
            }
        }
    }
    (nodes, order)
}

/// Splits `range` at its median along `axis`; returns the split point.
fn median(range: &mut [u32], centre: &[Vec3], axis: usize) -> usize {
    let mid = range.len() / 2;
    range.select_nth_unstable_by(mid, |&a, &b| centre[a as usize][axis].total_cmp(&centre[b as usize][axis]));
    mid
}

/// Half the surface area of the box (min, max); 0 for an empty one.
fn half_area(min: Vec3, max: Vec3) -> f32 {
    let e = (max - min).max(Vec3::ZERO);
    e.x * e.y + e.y * e.z + e.z * e.x
}

/// The cheapest binned SAH split of `range` (partitioned in place), or `None` when a leaf is
/// cheaper and allowed.
fn sah(range: &mut [u32], lo: &[Vec3], hi: &[Vec3], centre: &[Vec3], cmin: Vec3, extent: Vec3) -> Option<usize> {
    let n = range.len();
    // Truncation toward zero; the clamp folds the largest centroid (f = BINS) into the last bin.
    let bin = |c: Vec3, axis: usize| (((c[axis] - cmin[axis]) / extent[axis] * BINS as f32) as usize).min(BINS - 1);
    let mut best: Option<(f32, usize, usize)> = None;
    let (mut all_min, mut all_max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for axis in 0..3 {
        if extent[axis] <= 0.0 {
            continue;
        }
        let mut count = [0usize; BINS];
        let mut bmin = [Vec3::splat(f32::INFINITY); BINS];
        let mut bmax = [Vec3::splat(f32::NEG_INFINITY); BINS];
        for &i in range.iter() {
            let b = bin(centre[i as usize], axis);
            count[b] += 1;
            bmin[b] = bmin[b].min(lo[i as usize]);
            bmax[b] = bmax[b].max(hi[i as usize]);
            all_min = all_min.min(lo[i as usize]);
            all_max = all_max.max(hi[i as usize]);
        }
        let mut right = [0f32; BINS];
        let (mut rmin, mut rmax) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for b in (1..BINS).rev() {
            rmin = rmin.min(bmin[b]);
            rmax = rmax.max(bmax[b]);
            right[b] = half_area(rmin, rmax);
        }
        let (mut lmin, mut lmax) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        let mut left_n = 0;
        for s in 1..BINS {
            lmin = lmin.min(bmin[s - 1]);
            lmax = lmax.max(bmax[s - 1]);
            left_n += count[s - 1];
            if left_n == 0 || left_n == n {
                continue;
            }
            let cost = half_area(lmin, lmax) * left_n as f32 + right[s] * (n - left_n) as f32;
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, s));
            }
        }
    }
    let (cost, axis, s) = best?;
    // A node visit costs about one triangle test; max(MIN_POSITIVE) guards a flat, zero-area box.
    if 1.0 + cost / half_area(all_min, all_max).max(f32::MIN_POSITIVE) >= n as f32 && n <= MAX_LEAF {
        return None;
    }
    let mut mid = 0;
    for k in 0..n {
        if bin(centre[range[k] as usize], axis) < s {
            range.swap(k, mid);
            mid += 1;
        }
    }
    Some(mid)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_triangle_is_in_one_leaf_inside_its_boxes() {
        let tris: Vec<[Vec3; 3]> = (0..500)
            .map(|k| {
                let x = (k as f32 * 0.37).sin() * 5.0;
                let y = (k as f32 * 0.11).cos() * 3.0;
                let p = Vec3::new(x, y, k as f32 * 0.01);
                [p, p + Vec3::X * 0.1, p + Vec3::Y * 0.1]
            })
            .collect();
        let (nodes, order) = build(&tris);
        let mut seen = vec![0; tris.len()];
        let mut stack = vec![(0usize, 0usize)];
        while let Some((i, depth)) = stack.pop() {
            assert!(depth < STACK);
            let nd = nodes[i];
            if nd.count > 0 {
                assert!(nd.count as usize <= MAX_LEAF);
                for s in nd.first..nd.first + nd.count {
                    let t = order[s as usize] as usize;
                    seen[t] += 1;
                    for p in tris[t] {
                        assert!(p.cmpge(nd.min).all() && p.cmple(nd.max).all());
                    }
                }
            } else {
                for c in [nd.first as usize, nd.first as usize + 1] {
                    assert!(nodes[c].min.cmpge(nd.min).all() && nodes[c].max.cmple(nd.max).all());
                    stack.push((c, depth + 1));
                }
            }
        }
        assert!(seen.iter().all(|&c| c == 1));
    }
}

//! A bounding volume hierarchy over boxes: binned SAH build, flat node array, ordered
//! traversal, any-hit early exit.
//!
//! Built top-down with the surface area heuristic evaluated over 16 centroid bins per axis
//! (Wald, "On fast construction of SAH-based bounding volume hierarchies", 2007). Nodes are 32
//! bytes (f32 box, child or primitive offset, primitive count) in one array; the two children
//! of a node are adjacent, so a visit tests both boxes and descends into the nearer first.
//!
//! Why not a crate: the glam-based candidate, `obvhs`, clamps every node's entry distance to an
//! absolute 1e-4 and quantises child boxes without padding, so geometry within 1e-4 of a ray's
//! origin (a shadow ray leaving a crease of a small or finely modelled mesh) is culled and boxes
//! can shrink by an ulp; the `bvh` crate is built on nalgebra. Shadow rays here start within a
//! few ulps of surfaces at any scene scale, so the slab test must be conservative
//! (`Aabb::hit` widens the exit distance by the rounding bound), and that is simplest to
//! guarantee in code of our own.

use super::aabb::{Aabb, SlabRay};
use glam::{Vec3, Vec3A};

/// One node: a leaf when `count > 0` (primitives `first .. first + count` of the order),
/// otherwise an interior node with children `first` and `first + 1`. Public (as
/// `geometry::BvhNode`) for the GPU renderer, which traverses the same nodes.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Node {
    pub min: Vec3,
    pub first: u32,
    pub max: Vec3,
    pub count: u32,
}

impl Node {
    #[inline(always)]
    fn aabb(&self) -> Aabb {
        Aabb { min: self.min.into(), max: self.max.into() }
    }
}

/// The hierarchy. Primitives are referred to by their slot in [`Bvh::order`]: slot `s` holds
/// the input box `order[s]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Bvh {
    nodes: Vec<Node>,
    /// Input index of the primitive in each slot.
    pub order: Vec<u32>,
}

/// Centroid bins per axis.
const BINS: usize = 16;
/// Leaves are split when they hold more primitives than this, whatever the SAH says.
const MAX_LEAF: usize = 8;
/// Cost of visiting a node relative to testing one primitive (both about one box or triangle
/// test).
const TRAVERSAL_COST: f32 = 1.0;
/// Below this depth splits are chosen by the SAH; deeper ones split at the median, which
/// bounds the depth by this plus log2 of the primitive count (well within the traversal
/// stack) even for inputs that make the SAH peel one primitive at a time.
const SAH_DEPTH: u32 = 48;
/// Traversal stack size: SAH_DEPTH + log2(2^32) levels, each pushing at most one node.
pub const STACK: usize = 96;

struct Task {
    node: usize,
    start: usize,
    end: usize,
    depth: u32,
}

impl Bvh {
    /// Builds the hierarchy over `bounds` (one box per primitive; none may be empty or
    /// non-finite).
    pub fn build(bounds: &[Aabb]) -> Bvh {
        if bounds.is_empty() {
            return Bvh::default();
        }
        let centroids: Vec<Vec3A> = bounds.iter().map(Aabb::centroid).collect();
        let mut order: Vec<u32> = (0..bounds.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * bounds.len());
        nodes.push(Node { min: Vec3::ZERO, first: 0, max: Vec3::ZERO, count: 0 });
        let mut tasks = vec![Task { node: 0, start: 0, end: bounds.len(), depth: 0 }];
        while let Some(task) = tasks.pop() {
            let range = &mut order[task.start..task.end];
            let mut bb = Aabb::EMPTY;
            let mut cb = Aabb::EMPTY;
            for &i in range.iter() {
                bb = bb.union(&bounds[i as usize]);
                cb.grow(centroids[i as usize]);
            }
            nodes[task.node].min = bb.min.into();
            nodes[task.node].max = bb.max.into();
            let n = range.len();
            let leaf = |nodes: &mut Vec<Node>| {
                nodes[task.node].first = task.start as u32;
                nodes[task.node].count = n as u32;
            };
            if n == 1 {
                leaf(&mut nodes);
                continue;
            }
            let extent = cb.max - cb.min;
            let mid = if extent.max_element() <= 0.0 {
                // All centroids coincide: no split separates them.
                if n <= MAX_LEAF {
                    leaf(&mut nodes);
                    continue;
                }
                n / 2
            } else if task.depth >= SAH_DEPTH {
                median_split(range, &centroids, extent.max_position())
            } else {
                match sah_split(range, bounds, &centroids, &cb, bb.half_area()) {
                    Some(mid) => mid,
                    None if n <= MAX_LEAF => {
                        leaf(&mut nodes);
                        continue;
                    }
                    None => median_split(range, &centroids, extent.max_position()),
                }
            };
            let left = nodes.len();
            nodes.push(Node { min: Vec3::ZERO, first: 0, max: Vec3::ZERO, count: 0 });
            nodes.push(Node { min: Vec3::ZERO, first: 0, max: Vec3::ZERO, count: 0 });
            nodes[task.node].first = left as u32;
            nodes[task.node].count = 0;
            let depth = task.depth + 1;
            tasks.push(Task { node: left + 1, start: task.start + mid, end: task.end, depth });
            tasks.push(Task { node: left, start: task.start, end: task.start + mid, depth });
        }
        Bvh { nodes, order }
    }

    /// The nodes, root first.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The root's box, or `None` for an empty hierarchy.
    pub fn bounds(&self) -> Option<Aabb> {
        self.nodes.first().map(Node::aabb)
    }

    /// Finds the nearest hit: `hit(slot, t_limit)` tests a primitive and returns its distance
    /// if it is hit closer than `t_limit`. Leaves are visited nearest box first, and boxes
    /// farther than the nearest hit so far are skipped.
    #[inline]
    pub fn traverse(&self, o: Vec3A, d: Vec3A, t_max: f32, mut hit: impl FnMut(u32, f32) -> Option<f32>) {
        let Some(root) = self.nodes.first() else { return };
        let ray = SlabRay::new(o, d);
        let mut t_best = t_max;
        if root.aabb().hit(&ray, t_best).is_none() {
            return;
        }
        let mut stack = [(0u32, 0f32); STACK];
        let mut sp = 0;
        let mut node = root;
        loop {
            if node.count > 0 {
                for slot in node.first..node.first + node.count {
                    if let Some(t) = hit(slot, t_best) {
                        t_best = t;
                    }
                }
            } else {
                let l = &self.nodes[node.first as usize];
                let r = &self.nodes[node.first as usize + 1];
                match (l.aabb().hit(&ray, t_best), r.aabb().hit(&ray, t_best)) {
                    (Some(tl), Some(tr)) => {
                        let (near, far, t_far) = if tl <= tr { (l, node.first + 1, tr) } else { (r, node.first, tl) };
                        stack[sp] = (far, t_far);
                        sp += 1;
                        node = near;
                        continue;
                    }
                    (Some(_), None) => {
                        node = l;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = r;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // Pop the next node whose box starts before the nearest hit.
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                let (next, t_entry) = stack[sp];
                if t_entry < t_best {
                    node = &self.nodes[next as usize];
                    break;
                }
            }
        }
    }

    /// Whether `hit(slot)` is true for some primitive whose box the ray meets in
    /// [0, `t_max`); stops at the first.
    #[inline]
    pub fn any(&self, o: Vec3A, d: Vec3A, t_max: f32, mut hit: impl FnMut(u32) -> bool) -> bool {
        let Some(root) = self.nodes.first() else { return false };
        let ray = SlabRay::new(o, d);
        if root.aabb().hit(&ray, t_max).is_none() {
            return false;
        }
        let mut stack = [0u32; STACK];
        let mut sp = 0;
        let mut node = root;
        loop {
            if node.count > 0 {
                if (node.first..node.first + node.count).any(&mut hit) {
                    return true;
                }
            } else {
                let l = &self.nodes[node.first as usize];
                let r = &self.nodes[node.first as usize + 1];
                match (l.aabb().hit(&ray, t_max).is_some(), r.aabb().hit(&ray, t_max).is_some()) {
                    (true, true) => {
                        stack[sp] = node.first + 1;
                        sp += 1;
                        node = l;
                        continue;
                    }
                    (true, false) => {
                        node = l;
                        continue;
                    }
                    (false, true) => {
                        node = r;
                        continue;
                    }
                    (false, false) => {}
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            node = &self.nodes[stack[sp] as usize];
        }
    }
}

/// Reorders `range` so that its first half has the smaller centroids along `axis`; returns the
/// split point.
fn median_split(range: &mut [u32], centroids: &[Vec3A], axis: usize) -> usize {
    let mid = range.len() / 2;
    range.select_nth_unstable_by(mid, |&a, &b| centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis]));
    mid
}

/// The cheapest binned SAH split of `range`, partitioned in place; `None` when no split is
/// cheaper than a leaf.
fn sah_split(range: &mut [u32], bounds: &[Aabb], centroids: &[Vec3A], cb: &Aabb, area: f32) -> Option<usize> {
    let n = range.len();
    let extent = cb.max - cb.min;
    let bin_of = |c: Vec3A, axis: usize| -> usize {
        let f = (c[axis] - cb.min[axis]) / extent[axis] * BINS as f32;
        // Truncation toward zero; the clamp folds the maximum centroid (f = BINS) into the
        // last bin.
        (f as usize).min(BINS - 1)
    };
    let mut best: Option<(f32, usize, usize)> = None;
    for axis in 0..3 {
        if extent[axis] <= 0.0 {
            continue;
        }
        let mut counts = [0usize; BINS];
        let mut boxes = [Aabb::EMPTY; BINS];
        for &i in range.iter() {
            let b = bin_of(centroids[i as usize], axis);
            counts[b] += 1;
            boxes[b] = boxes[b].union(&bounds[i as usize]);
        }
        // Sweep from the right, then from the left, costing each boundary.
        let mut right_area = [0f32; BINS];
        let mut acc = Aabb::EMPTY;
        for b in (1..BINS).rev() {
            acc = acc.union(&boxes[b]);
            right_area[b] = acc.half_area();
        }
        let mut acc = Aabb::EMPTY;
        let mut left_n = 0;
        for split in 1..BINS {
            acc = acc.union(&boxes[split - 1]);
            left_n += counts[split - 1];
            let right_n = n - left_n;
            if left_n == 0 || right_n == 0 {
                continue;
            }
            let cost = acc.half_area() * left_n as f32 + right_area[split] * right_n as f32;
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, split));
            }
        }
    }
    let (cost, axis, split) = best?;
    let split_cost = TRAVERSAL_COST + cost / area.max(f32::MIN_POSITIVE);
    if split_cost >= n as f32 && n <= MAX_LEAF {
        return None;
    }
    let mut mid = 0;
    for k in 0..n {
        if bin_of(centroids[range[k] as usize], axis) < split {
            range.swap(k, mid);
            mid += 1;
        }
    }
    Some(mid)
}

//! A bounding volume hierarchy over boxes: binned SAH build, flat node array, ordered
//! traversal, any-hit early exit.
//!
//! Built top-down with the surface area heuristic evaluated over 16 centroid bins per axis
//! (Wald, "On fast construction of SAH-based bounding volume hierarchies", 2007). Nodes are 32
//! bytes (f32 box, child or primitive offset, primitive count) in one array; the two children
//! of a node are adjacent. That binary tree is what the GPU renderer traverses. The CPU
//! traverses it collapsed into a 4-wide tree, a single ray at a time with the four child boxes
//! of a node tested at once in SIMD lanes (Wald, Benthin and Boulos, "Getting rid of packets:
//! efficient SIMD single-ray traversal using multi-branching BVHs", 2008): no horizontal
//! reduction per box, and fewer, larger visits. Each wide node takes up to four boxes from the
//! binary levels below it, opening the interior child with the largest box first.
//! Leaves are offered whole (`traverse_leaves`, `any_leaf`), so that a caller can test their
//! primitives several at once, as meshes do their triangles; the SAH then counts a leaf by the
//! tests it takes (`build`'s `width`).
//!
//! Why not a crate: the glam-based candidate, `obvhs`, clamps every node's entry distance to an
//! absolute 1e-4 and quantises child boxes without padding, so geometry within 1e-4 of a ray's
//! origin (a shadow ray leaving a crease of a small or finely modelled mesh) is culled and boxes
//! can shrink by an ulp; the `bvh` crate is built on nalgebra. Shadow rays here start within a
//! few ulps of surfaces at any scene scale, so the slab test must be conservative
//! (`Aabb::hit` widens the exit distance by the rounding bound), and that is simplest to
//! guarantee in code of our own.

use super::aabb::{Aabb, EXIT_WIDEN, SlabRay};
use glam::{Vec3, Vec3A, Vec4};
use std::mem::MaybeUninit;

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

/// One node of the 4-wide tree: four child boxes as lanes (min x, y, z, then max x, y, z),
/// and per lane a node index (`count == 0`) or a leaf's primitives `first .. first + count`.
/// A node with fewer than four children fills the rest with [`Node4::NONE`]'s lanes. 128
/// bytes, aligned to cache lines: a visit reads two.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
struct Node4 {
    bounds: [Vec4; 6],
    first: [u32; 4],
    count: [u32; 4],
}

impl Node4 {
    /// No child: the box [+inf, +inf]^3, which no ray meets. Along an axis whose reciprocal
    /// direction is positive both slab distances are +inf, so the entry distance is +inf;
    /// along one where it is negative both are -inf, so the exit distance is -inf. (The
    /// reciprocal is never 0, see [`SlabRay::new`], and origins are finite.)
    const NONE: ([Vec3; 2], u32, u32) = ([Vec3::INFINITY, Vec3::INFINITY], 0, 0);

    /// A node of up to four children, each (box as [min, max], first, count).
    fn new(children: &[([Vec3; 2], u32, u32)]) -> Node4 {
        let lanes: [([Vec3; 2], u32, u32); 4] =
            std::array::from_fn(|k| children.get(k).copied().unwrap_or(Node4::NONE));
        let axis = |side: usize, a: usize| Vec4::from_array(lanes.map(|l| l.0[side][a]));
        Node4 {
            bounds: [axis(0, 0), axis(0, 1), axis(0, 2), axis(1, 0), axis(1, 1), axis(1, 2)],
            first: lanes.map(|l| l.1),
            count: lanes.map(|l| l.2),
        }
    }

    /// Each lane's entry distance where the ray meets its box in [0, `t_max`) (+inf in the
    /// others): [`Aabb::hit`] on four boxes, the same operations lane by lane.
    #[inline(always)]
    fn hit(&self, ray: &SlabRay4, t_max: f32) -> Vec4 {
        let [lx, ly, lz, hx, hy, hz] = self.bounds;
        let (x0, x1) = ((lx - ray.o[0]) * ray.inv_d[0], (hx - ray.o[0]) * ray.inv_d[0]);
        let (y0, y1) = ((ly - ray.o[1]) * ray.inv_d[1], (hy - ray.o[1]) * ray.inv_d[1]);
        let (z0, z1) = ((lz - ray.o[2]) * ray.inv_d[2], (hz - ray.o[2]) * ray.inv_d[2]);
        let near = x0.min(x1).max(y0.min(y1)).max(z0.min(z1)).max(Vec4::ZERO);
        let far = x0.max(x1).min(y0.max(y1)).min(z0.max(z1)) * EXIT_WIDEN;
        let met = near.cmple(far) & near.cmplt(Vec4::splat(t_max));
        Vec4::select(met, near, Vec4::INFINITY)
    }
}

/// A [`SlabRay`] with each component in all four lanes.
struct SlabRay4 {
    o: [Vec4; 3],
    inv_d: [Vec4; 3],
}

impl SlabRay4 {
    fn new(r: &SlabRay) -> SlabRay4 {
        SlabRay4 { o: [0, 1, 2].map(|a| Vec4::splat(r.o[a])), inv_d: [0, 1, 2].map(|a| Vec4::splat(r.inv_d[a])) }
    }
}

/// An entry of the 4-wide traversal stack: a child (as in [`Node4`]) and its entry distance.
#[derive(Clone, Copy)]
struct Entry {
    first: u32,
    count: u32,
    t: f32,
}

/// The 4-wide traversal's stack: a visit pops one entry and pushes at most four, so the stack
/// grows by at most three per level of the tree, whose depth is at most the binary tree's.
const STACK4: usize = 3 * STACK + 1;

/// The hierarchy. Primitives are referred to by their slot in [`Bvh::order`]: slot `s` holds
/// the input box `order[s]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Bvh {
    nodes: Vec<Node>,
    /// The binary tree collapsed into a 4-wide one (root first), which the CPU traverses.
    wide: Vec<Node4>,
    /// Input index of the primitive in each slot.
    pub order: Vec<u32>,
}

/// Centroid bins per axis.
const BINS: usize = 16;
/// Leaves are split when they hold more primitives than this, whatever the SAH says.
const MAX_LEAF: usize = 8;
/// Cost of visiting a node relative to one leaf test (of one primitive, or of `width` at once:
/// a node visit tests four boxes at once, about as costly).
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
    /// non-finite) for a traversal that tests up to `width` primitives of a leaf at once, at the
    /// cost of one (the SAH counts a leaf of n primitives as ceil(n / width) tests).
    pub fn build(bounds: &[Aabb], width: usize) -> Bvh {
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
                match sah_split(range, bounds, &centroids, &cb, bb.half_area(), width) {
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
        let wide = collapse(&nodes);
        Bvh { nodes, wide, order }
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
    /// if it is hit closer than `t_limit`. Children are visited nearest box first, and boxes
    /// farther than the nearest hit so far are skipped.
    #[inline]
    pub fn traverse(&self, o: Vec3A, d: Vec3A, t_max: f32, mut hit: impl FnMut(u32, f32) -> Option<f32>) {
        self.traverse_leaves(o, d, t_max, |first, count, mut limit| {
            let mut nearest = None;
            for slot in first..first + count {
                if let Some(t) = hit(slot, limit) {
                    (nearest, limit) = (Some(t), t);
                }
            }
            nearest
        });
    }

    /// [`Bvh::traverse`] a leaf at a time: `leaf(first, count, t_limit)` tests the primitives in
    /// slots `first .. first + count` and returns the nearest distance closer than `t_limit`.
    #[inline]
    pub fn traverse_leaves(&self, o: Vec3A, d: Vec3A, t_max: f32, mut leaf: impl FnMut(u32, u32, f32) -> Option<f32>) {
        let Some(root) = self.nodes.first() else { return };
        let ray = SlabRay::new(o, d);
        let mut t_best = t_max;
        let Some(t_root) = root.aabb().hit(&ray, t_best) else { return };
        let ray = SlabRay4::new(&ray);
        let mut stack = [const { MaybeUninit::<Entry>::uninit() }; STACK4];
        // The root: a leaf when the binary root is one, else wide node 0.
        stack[0].write(Entry { first: if root.count > 0 { root.first } else { 0 }, count: root.count, t: t_root });
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            // SAFETY: entries below `sp` have been written (each push writes before it counts).
            let e = unsafe { stack[sp].assume_init() };
            if e.t >= t_best {
                continue;
            }
            if e.count > 0 {
                if let Some(t) = leaf(e.first, e.count, t_best) {
                    t_best = t;
                }
                continue;
            }
            let node = &self.wide[e.first as usize];
            let near = node.hit(&ray, t_best).to_array();
            // The met children, farthest first, so that the nearest is popped next.
            let mut met = [(0usize, 0f32); 4];
            let mut n = 0;
            for (k, &t) in near.iter().enumerate() {
                if t < f32::INFINITY {
                    let mut j = n;
                    while j > 0 && met[j - 1].1 < t {
                        met[j] = met[j - 1];
                        j -= 1;
                    }
                    met[j] = (k, t);
                    n += 1;
                }
            }
            for &(k, t) in &met[..n] {
                stack[sp].write(Entry { first: node.first[k], count: node.count[k], t });
                sp += 1;
            }
        }
    }

    /// Whether `hit(slot)` is true for some primitive whose box the ray meets in
    /// [0, `t_max`); stops at the first.
    #[inline]
    pub fn any(&self, o: Vec3A, d: Vec3A, t_max: f32, mut hit: impl FnMut(u32) -> bool) -> bool {
        self.any_leaf(o, d, t_max, |first, count| (first..first + count).any(&mut hit))
    }

    /// [`Bvh::any`] a leaf at a time: `leaf(first, count)` tells whether one of the primitives in
    /// slots `first .. first + count` is hit.
    #[inline]
    pub fn any_leaf(&self, o: Vec3A, d: Vec3A, t_max: f32, mut leaf: impl FnMut(u32, u32) -> bool) -> bool {
        let Some(root) = self.nodes.first() else { return false };
        let ray = SlabRay::new(o, d);
        if root.aabb().hit(&ray, t_max).is_none() {
            return false;
        }
        if root.count > 0 {
            return leaf(root.first, root.count);
        }
        let ray = SlabRay4::new(&ray);
        let mut stack = [const { MaybeUninit::<u32>::uninit() }; STACK4];
        stack[0].write(0);
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            // SAFETY: entries below `sp` have been written (each push writes before it counts).
            let node = &self.wide[unsafe { stack[sp].assume_init() } as usize];
            let near = node.hit(&ray, t_max).to_array();
            for k in 0..4 {
                if near[k] < f32::INFINITY {
                    if node.count[k] > 0 {
                        if leaf(node.first[k], node.count[k]) {
                            return true;
                        }
                    } else {
                        stack[sp].write(node.first[k]);
                        sp += 1;
                    }
                }
            }
        }
        false
    }
}

/// The binary tree `nodes` as a 4-wide tree, root first (empty when the binary root is a leaf,
/// which traversal handles on its own). Each wide node takes an interior binary node's two
/// children and opens the one with the larger box (the likelier to be visited) while it has
/// fewer than four and an interior one is left; its interior children become wide nodes in turn.
fn collapse(nodes: &[Node]) -> Vec<Node4> {
    let mut wide = Vec::new();
    if nodes.first().is_none_or(|r| r.count > 0) {
        return wide;
    }
    // (binary node to collapse, wide slot to fill)
    let mut tasks = vec![(0usize, 0usize)];
    wide.push(Node4::new(&[]));
    while let Some((b, slot)) = tasks.pop() {
        let mut kids = vec![nodes[b].first as usize, nodes[b].first as usize + 1];
        while kids.len() < 4 {
            let open = (0..kids.len())
                .filter(|&k| nodes[kids[k]].count == 0)
                .max_by(|&i, &j| nodes[kids[i]].aabb().half_area().total_cmp(&nodes[kids[j]].aabb().half_area()));
            let Some(k) = open else { break };
            let first = nodes[kids[k]].first as usize;
            kids.splice(k..=k, [first, first + 1]);
        }
        let lanes: Vec<([Vec3; 2], u32, u32)> = kids
            .iter()
            .map(|&c| {
                let n = &nodes[c];
                let target = if n.count > 0 {
                    n.first
                } else {
                    wide.push(Node4::new(&[]));
                    tasks.push((c, wide.len() - 1));
                    (wide.len() - 1) as u32
                };
                ([n.min, n.max], target, n.count)
            })
            .collect();
        wide[slot] = Node4::new(&lanes);
    }
    wide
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
fn sah_split(
    range: &mut [u32],
    bounds: &[Aabb],
    centroids: &[Vec3A],
    cb: &Aabb,
    area: f32,
    width: usize,
) -> Option<usize> {
    let n = range.len();
    let tests = |n: usize| n.div_ceil(width) as f32;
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
            let cost = acc.half_area() * tests(left_n) + right_area[split] * tests(right_n);
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, split));
            }
        }
    }
    let (cost, axis, split) = best?;
    let split_cost = TRAVERSAL_COST + cost / area.max(f32::MIN_POSITIVE);
    if split_cost >= tests(n) && n <= MAX_LEAF {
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

#[cfg(test)]
mod tests {
    use super::*;
    use lobes::rng::Rng;

    /// Random small boxes in the unit cube, many enough for a tree of several levels.
    fn boxes(n: usize) -> Vec<Aabb> {
        let mut rng = Rng::new(5);
        (0..n)
            .map(|_| {
                let c = Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform());
                let h = Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform()) * 0.05;
                Aabb { min: c - h, max: c + h }
            })
            .collect()
    }

    #[test]
    fn the_wide_tree_holds_every_slot_once_under_its_binary_boxes() {
        let bvh = Bvh::build(&boxes(500), 1);
        let mut seen = vec![0u32; 500];
        let mut stack = vec![0usize];
        while let Some(w) = stack.pop() {
            let node = &bvh.wide[w];
            for k in 0..4 {
                let lane = |a: usize| node.bounds[a].to_array()[k];
                if lane(0) == f32::INFINITY {
                    assert_eq!(lane(3), f32::INFINITY, "an empty lane is the box at +inf");
                    continue;
                }
                if node.count[k] > 0 {
                    for slot in node.first[k]..node.first[k] + node.count[k] {
                        seen[slot as usize] += 1;
                        let b = boxes(500)[bvh.order[slot as usize] as usize];
                        assert!((0..3).all(|a| lane(a) <= b.min[a] && b.max[a] <= lane(a + 3)));
                    }
                } else {
                    stack.push(node.first[k] as usize);
                }
            }
        }
        assert!(seen.iter().all(|&c| c == 1));
        // A node has two to four children, and fewer than four only when all are leaves (an
        // interior one would have been opened).
        for node in &bvh.wide {
            let used = (0..4).filter(|&k| node.bounds[0].to_array()[k] < f32::INFINITY).count();
            assert!(used >= 2);
            assert!(used == 4 || (0..used).all(|k| node.count[k] > 0));
        }
    }

    #[test]
    fn wide_traversal_offers_every_met_box_and_finds_the_nearest() {
        let input = boxes(500);
        let bvh = Bvh::build(&input, 1);
        let mut rng = Rng::new(6);
        for _ in 0..200 {
            let o = Vec3A::new(rng.uniform(), rng.uniform(), rng.uniform()) * 1.4 - 0.2;
            let d = Vec3A::new(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5).normalize();
            let t_max = 2.0 * rng.uniform();
            let ray = SlabRay::new(o, d);
            let want: Vec<u32> =
                (0..input.len() as u32).filter(|&i| input[i as usize].hit(&ray, t_max).is_some()).collect();
            // Every primitive whose box the ray meets is offered (with the others of its leaf),
            // once.
            let mut offered = Vec::new();
            bvh.traverse(o, d, t_max, |slot, _| {
                offered.push(bvh.order[slot as usize]);
                None
            });
            offered.sort();
            assert!(offered.windows(2).all(|w| w[0] < w[1]));
            assert!(want.iter().all(|i| offered.binary_search(i).is_ok()));
            // With each primitive's box standing in for it, the nearest hit is the nearest entry.
            let entry = |i: u32, limit: f32| input[i as usize].hit(&ray, limit);
            let mut nearest = None;
            bvh.traverse(o, d, t_max, |slot, limit| {
                let t = entry(bvh.order[slot as usize], limit)?;
                nearest = Some(t);
                Some(t)
            });
            let want_nearest = want.iter().filter_map(|&i| entry(i, t_max)).min_by(f32::total_cmp);
            assert_eq!(nearest, want_nearest);
            let any = bvh.any(o, d, t_max, |slot| input[bvh.order[slot as usize] as usize].hit(&ray, t_max).is_some());
            assert_eq!(any, !want.is_empty());
        }
    }
}

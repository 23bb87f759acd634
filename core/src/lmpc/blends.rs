//! The blended polygons of the transfer rows, kept from one replan to the next.
//!
//! Every replan writes, for each interval where the CoP moves between supports or a foot
//! swings, the control points of the CoP's cubic inside the blends `w A + (1 - w) B` of the two
//! regions (Minkowski sums of the rotated polygons, [`ConvexPolygon::set_weighted_sum`]). A walk
//! that does not turn meets the same few pairs (the same soles at the same yaws, the same
//! weights) at every tick, so each blend is computed once and looked up after that: the key is
//! every input bit for bit (both polygons' vertices, both yaws, the weight), so a hit returns
//! exactly the polygon the computation would give.

use crate::geometry::{ConvexPolygon, HullScratch, Vec2, Weighted};

/// Blends kept: the two weights of a horizon's worth of distinct support pairs.
const SLOTS: usize = 32;

/// A blend computed before, with the inputs it was computed from.
#[derive(Debug, Clone)]
struct Slot {
    /// `[w_a, w_b, yaw_a, yaw_b, |A|, A's vertices (x, y)..., B's vertices...]`; empty: unused.
    key: Vec<f64>,
    polygon: ConvexPolygon,
}

/// A fixed set of blends, replaced round-robin; nothing is allocated while the polygons have
/// at most `max_vertices` vertices.
#[derive(Debug, Clone)]
pub(super) struct BlendCache {
    slots: Vec<Slot>,
    /// The slot the next miss overwrites.
    next: usize,
    /// The slot after the one last asked for, where the next look-up starts.
    hint: usize,
    /// The key of the blend asked for.
    key: Vec<f64>,
    points: Vec<Vec2>,
    hull: HullScratch,
}

impl BlendCache {
    /// Room for blends of polygons of up to `max_vertices` vertices each.
    pub(super) fn new(max_vertices: usize) -> Self {
        let key_len = 5 + 4 * max_vertices;
        let sums = max_vertices * max_vertices;
        // A polygon with room for the vertices of the sum of two such polygons.
        let ring: Vec<Vec2> = (0..2 * max_vertices)
            .map(|k| {
                let a = k as f64 * std::f64::consts::PI / max_vertices as f64;
                Vec2::new(a.cos(), a.sin())
            })
            .collect();
        let polygon = ConvexPolygon::hull(&ring)
            .unwrap_or_else(|| ConvexPolygon::rectangle(Vec2::zeros(), 1.0, 1.0));
        Self {
            slots: (0..SLOTS)
                .map(|_| Slot {
                    key: Vec::with_capacity(key_len),
                    polygon: polygon.clone(),
                })
                .collect(),
            next: 0,
            hint: 0,
            key: Vec::with_capacity(key_len),
            points: Vec::with_capacity(2 * sums),
            hull: HullScratch::with_capacity(sums),
        }
    }

    /// The blend `a.weight A + b.weight B` of the two rotated polygons, computed on the first
    /// request and looked up after that; `None` for a degenerate blend.
    pub(super) fn blend(&mut self, [a, b]: [Weighted<'_>; 2]) -> Option<&ConvexPolygon> {
        self.key.clear();
        self.key.extend([a.weight, b.weight, a.yaw_rad, b.yaw_rad]);
        self.key.push(a.polygon.vertices().len() as f64);
        for w in [&a, &b] {
            self.key
                .extend(w.polygon.vertices().iter().flat_map(|v| [v.x, v.y]));
        }
        let same = |k: &[f64]| {
            k.len() == self.key.len()
                && k.iter()
                    .zip(&self.key)
                    .all(|(u, v)| u.to_bits() == v.to_bits())
        };
        // A replan asks for its blends in the order the one before did: look from the slot
        // after the last one asked for.
        let found = (0..SLOTS)
            .map(|k| (self.hint + k) % SLOTS)
            .find(|&i| same(&self.slots[i].key));
        let index = match found {
            Some(i) => i,
            None => {
                let i = self.next;
                self.next = (self.next + 1) % SLOTS;
                let slot = &mut self.slots[i];
                slot.key.clear();
                if !slot
                    .polygon
                    .set_weighted_sum([a, b], &mut self.points, &mut self.hull)
                {
                    return None;
                }
                slot.key.extend_from_slice(&self.key);
                i
            }
        };
        self.hint = (index + 1) % SLOTS;
        Some(&self.slots[index].polygon)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every request, hit or miss, gives the polygon a fresh computation gives, bit for bit:
    /// a pair asked again, a changed yaw, a changed weight, more distinct pairs than slots
    /// (evicted and computed again), and another polygon.
    #[test]
    fn a_cached_blend_is_the_computed_one() {
        let sole = ConvexPolygon::rectangle(Vec2::new(0.01, 0.0), 0.1, 0.05);
        let others: Vec<_> = (0..3)
            .map(|r| ConvexPolygon::rectangle(Vec2::new(0.0, 0.02 + 0.01 * r as f64), 0.08, 0.04))
            .collect();
        let mut cache = BlendCache::new(8);
        let fresh = |a: Weighted<'_>, b: Weighted<'_>| {
            let mut p = ConvexPolygon::rectangle(Vec2::zeros(), 1.0, 1.0);
            let mut points = Vec::new();
            assert!(p.set_weighted_sum([a, b], &mut points, &mut HullScratch::default()));
            p
        };
        let term = |polygon, yaw_rad, weight| Weighted {
            polygon,
            yaw_rad,
            weight,
        };
        for (round, other) in others.iter().enumerate() {
            for k in 0..(SLOTS + 5) {
                let yaw = 0.01 * k as f64;
                let w = if k % 2 == 0 { 2.0 / 3.0 } else { 1.0 / 3.0 };
                let want = fresh(term(&sole, yaw, w), term(other, -yaw, 1.0 - w));
                let got = cache
                    .blend([term(&sole, yaw, w), term(other, -yaw, 1.0 - w)])
                    .unwrap();
                let bits = |p: &ConvexPolygon| -> Vec<(u64, u64)> {
                    p.vertices()
                        .iter()
                        .map(|v| (v.x.to_bits(), v.y.to_bits()))
                        .collect()
                };
                assert_eq!(bits(got), bits(&want), "round {round}, pair {k}");
            }
        }
        // The same pair twice in a row is a hit: the slot is not overwritten.
        let next = cache.next;
        cache.blend([term(&sole, 0.0, 0.5), term(&sole, 0.0, 0.5)]);
        cache.blend([term(&sole, 0.0, 0.5), term(&sole, 0.0, 0.5)]);
        assert_eq!(cache.next, (next + 1) % SLOTS);
    }
}

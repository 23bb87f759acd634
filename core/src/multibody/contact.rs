//! The ground reaction in the stance legs' joint torques (issue 16): the RNEA of
//! [`MultiBody::inverse_dynamics`] runs from the waist, so its joint torques are those of legs
//! hanging from a waist moved along the reference, and its root wrench `W` is what the ground
//! must exert. Here `W` is distributed over the soles in contact and each sole's share is
//! taken off the torques of the joints between the root and that sole, so that the stance
//! legs carry the body: the torques of the energy criteria (3.18)-(3.19).
//!
//! Which link the ground pushes, per foot ([`MultiBody::contact_link`]): the sole link of a
//! flat foot, the toe link of a heel lifted about its toe (the toe joint is then on the path
//! and carries the foot's share). A flat foot with a toe joint is pushed on its sole link:
//! the toe joint carries nothing of the ground reaction (the split of a flat foot's pressure
//! between its heel and toe plates is not modelled).
//!
//! The split ([`MultiBody::distribute_contact_wrench`]): in single support the stance sole
//! takes all of `W`. In double support the weights `alpha_L + alpha_R = 1` come from where the
//! CoP of `W` lies between the two contact points `p_L`, `p_R` (the contact links' origins):
//! `alpha_L = clamp((p - p_R) . (p_L - p_R) / |p_L - p_R|^2, 0, 1)` in the horizontal plane
//! (the force-ratio rule of a wrench distribution, `trackers-and-plants.md` "Wrench
//! distribution", without its QP), `1/2` each when `W` presses nothing. Sole `i` takes the
//! force `f_i = alpha_i f` applied at `p_i`, plus the share `alpha_i` of the moment the two
//! forces at the contact points leave over: `n_i = p_i x f_i + alpha_i (n_O - sum_k p_k x f_k)`
//! (about the world origin), so that `W_L + W_R = W` exactly.

use nalgebra::Vector3;

use super::MultiBody;
use super::dynamics::Wrench;
use super::kinematics::MultiBodyState;
use crate::robot::Foot;

impl MultiBody {
    /// The link the ground pushes under `foot`: its leg's sole link, or its toe link when the
    /// heel is lifted (`toe_rad != 0`) about a toe joint. `None` for a tree without legs.
    pub fn contact_link(&self, foot: Foot, toe_rad: f64) -> Option<usize> {
        let leg = self.leg(foot)?;
        Some(match leg.toe {
            Some(toe) if toe_rad != 0.0 => toe.link,
            _ => leg.sole_link,
        })
    }

    /// The share of the root wrench `wrench` each contact link (`[left, right]`, `None` for a
    /// foot off the ground) takes, by the split of the module's documentation, at the state's
    /// last kinematics. Both `None` (a flight): no share. Allocation-free.
    pub fn distribute_contact_wrench(
        &self,
        state: &MultiBodyState,
        wrench: &Wrench,
        contact_links: [Option<usize>; 2],
    ) -> [Option<Wrench>; 2] {
        let point = |link: usize| state.links[link].pose.translation.vector;
        match contact_links {
            [None, None] => [None, None],
            [Some(_), None] => [Some(*wrench), None],
            [None, Some(_)] => [None, Some(*wrench)],
            [Some(left), Some(right)] => {
                let (p_l, p_r) = (point(left), point(right));
                let ground_z_m = 0.5 * (p_l.z + p_r.z);
                let alpha_l = wrench
                    .cop_m(ground_z_m)
                    .map_or(0.5, |cop| left_weight(cop, &p_l, &p_r));
                let alphas = [alpha_l, 1.0 - alpha_l];
                let forces = alphas.map(|a| a * wrench.force_n);
                let residual = wrench.moment_n_m - p_l.cross(&forces[0]) - p_r.cross(&forces[1]);
                let share = |i: usize, p: &Vector3<f64>| Wrench {
                    force_n: forces[i],
                    moment_n_m: p.cross(&forces[i]) + alphas[i] * residual,
                };
                [Some(share(0, &p_l)), Some(share(1, &p_r))]
            }
        }
    }

    /// Takes each contact link's wrench (`[left, right]`, as
    /// [`MultiBody::distribute_contact_wrench`] gives) off the joint torques `torques_n_m` of
    /// [`MultiBody::inverse_dynamics`]: for every joint j between the root and the contact
    /// link, `tau_j -= z_j . (n_i - o_j x f_i)`, `o_j` the joint's origin (its child link's
    /// frame origin), `z_j` its world axis, `n_i` the wrench's moment about the world origin.
    /// Uses the state's last kinematics and leaves its `joint_force_n` / `joint_moment_n_m` as
    /// the RNEA left them (of legs hanging from the root); allocation-free.
    pub fn apply_contact_wrenches(
        &self,
        state: &MultiBodyState,
        contact_links: [Option<usize>; 2],
        wrenches: &[Option<Wrench>; 2],
        torques_n_m: &mut [f64],
    ) {
        assert_eq!(torques_n_m.len(), self.dof(), "torque length");
        for (link, wrench) in contact_links.into_iter().zip(wrenches) {
            let (Some(mut k), Some(w)) = (link, wrench) else {
                continue;
            };
            loop {
                let link = &self.links[k];
                if let Some(j) = link.q_index {
                    let s = &state.links[k];
                    let z = s.pose.rotation * link.joint_axis.into_inner();
                    let origin = s.pose.translation.vector;
                    torques_n_m[j] -= z.dot(&(w.moment_n_m - origin.cross(&w.force_n)));
                }
                match link.parent {
                    Some(p) => k = p,
                    None => break,
                }
            }
        }
    }
}

/// `alpha_L`: where the CoP `cop` lies along the horizontal segment from `p_r` (0) to `p_l`
/// (1), clamped to `[0, 1]`; `1/2` for coincident points.
fn left_weight(cop: [f64; 2], p_l: &Vector3<f64>, p_r: &Vector3<f64>) -> f64 {
    let (dx, dy) = (p_l.x - p_r.x, p_l.y - p_r.y);
    let length2 = dx * dx + dy * dy;
    if length2 <= f64::EPSILON {
        return 0.5;
    }
    (((cop[0] - p_r.x) * dx + (cop[1] - p_r.y) * dy) / length2).clamp(0.0, 1.0)
}

#[cfg(test)]
#[path = "contact_tests.rs"]
mod tests;

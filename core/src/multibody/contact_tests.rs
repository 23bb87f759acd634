//! The contact wrench in the joint torques on `robots/hrp2.urdf` (and `hrp2-toes.urdf`):
//! the split sums to the root wrench, every torque of a static pose balances the gravity and
//! the contact wrenches outside the joint's subtree (computed link by link, independently of
//! the path walk), the swing leg keeps its RNEA torques, and the virtual-work identity
//! `sum_j tau_j dq_j = dV - W_c . dx_c` holds for small motions of the stance leg.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use super::super::tests::{Hrp2, Rng, hrp2, robot_dir};
use super::*;
use crate::multibody::{GRAVITY_M_S2, RootMotion};
use crate::robot::RobotFile;

/// The waist height of half-sitting with the soles on `z = 0` (hrp2.urdf).
const HALF_SITTING_WAIST_Z_M: f64 = 0.648702;

/// True when link `k` is `top` or hangs below it.
fn in_subtree(model: &MultiBody, mut k: usize, top: usize) -> bool {
    loop {
        if k == top {
            return true;
        }
        match model.links()[k].parent {
            Some(p) => k = p,
            None => return false,
        }
    }
}

/// The torque of every joint of a static pose from the equilibrium of what is *outside* the
/// joint's subtree (its parent side): gravity on those links and the contact wrenches applied
/// there, about the joint's origin and axis.
fn parent_side_torques(
    model: &MultiBody,
    state: &MultiBodyState,
    contact_links: [Option<usize>; 2],
    wrenches: &[Option<Wrench>; 2],
) -> Vec<f64> {
    let mut tau = vec![0.0; model.dof()];
    for (top, link) in model.links().iter().enumerate() {
        let Some(j) = link.q_index else { continue };
        let s = &state.links[top];
        let (z, o) = (
            s.pose.rotation * link.joint_axis.into_inner(),
            s.pose.translation.vector,
        );
        let mut moment = Vector3::zeros();
        for (k, l) in model.links().iter().enumerate() {
            if !in_subtree(model, k, top) {
                let weight = Vector3::new(0.0, 0.0, -l.mass_kg * GRAVITY_M_S2);
                moment += (state.links[k].com_m - o).cross(&weight);
            }
        }
        for (c, w) in contact_links.iter().zip(wrenches) {
            if let (Some(c), Some(w)) = (c, w)
                && !in_subtree(model, *c, top)
            {
                moment += w.moment_n_m - o.cross(&w.force_n);
            }
        }
        tau[j] = z.dot(&moment);
    }
    tau
}

/// Half-sitting at rest with the waist at `(x_m, y_m)` and the soles on `z = 0`: the state,
/// the RNEA torques (legs hanging from the waist) and the root wrench.
fn half_sitting_at_rest(h: &Hrp2, x_m: f64, y_m: f64) -> (MultiBodyState, Vec<f64>, Wrench) {
    let n = h.model.dof();
    let mut state = MultiBodyState::new(&h.model);
    let (zeros, mut tau) = (vec![0.0; n], vec![0.0; n]);
    let root = RootMotion::at_rest(Isometry3::translation(x_m, y_m, HALF_SITTING_WAIST_Z_M));
    let wrench =
        h.model
            .inverse_dynamics(&root, &h.half_sitting, &zeros, &zeros, &mut state, &mut tau);
    (state, tau, wrench)
}

fn sole_links(model: &MultiBody) -> [Option<usize>; 2] {
    [Foot::Left, Foot::Right].map(|f| model.contact_link(f, 0.0))
}

fn knee(model: &MultiBody, foot: Foot) -> usize {
    model.leg(foot).expect("legs").q_indices[3]
}

/// Half-sitting on both feet: the shares sum to the root wrench, every torque balances its
/// parent side, and the knees carry the body (about half the weight times the knee's
/// horizontal lever to the sole), where the RNEA from the waist gives them a few N m.
#[test]
fn standing_on_both_feet_the_knees_hold_the_body_up() {
    let h = hrp2();
    let (state, mut tau, wrench) = half_sitting_at_rest(&h, 0.0, 0.0);
    let n = h.model.dof();
    let hanging = tau.clone();
    let links = sole_links(&h.model);
    let shares = h.model.distribute_contact_wrench(&state, &wrench, links);
    let [Some(left), Some(right)] = shares else {
        panic!("both feet carry a share: {shares:?}");
    };
    assert!((left.force_n + right.force_n - wrench.force_n).norm() < 1e-9);
    assert!((left.moment_n_m + right.moment_n_m - wrench.moment_n_m).norm() < 1e-9);
    // Half-sitting is symmetric: half the weight on each foot.
    let weight = h.model.mass_kg() * GRAVITY_M_S2;
    for share in [left, right] {
        assert!(
            (share.force_n.z - 0.5 * weight).abs() < 1e-6 * weight,
            "{share:?}"
        );
    }
    h.model
        .apply_contact_wrenches(&state, links, &shares, &mut tau);
    let balanced = parent_side_torques(&h.model, &state, links, &shares);
    for j in 0..n {
        assert!(
            (tau[j] - balanced[j]).abs() < 1e-9,
            "{}: {} N m, parent side {} N m",
            h.model.joint_names()[j],
            tau[j],
            balanced[j]
        );
    }
    for foot in [Foot::Left, Foot::Right] {
        let j = knee(&h.model, foot);
        let leg = h.model.leg(foot).expect("legs");
        let knee_x = state.links[leg.link_indices[3]].pose.translation.vector.x;
        let sole_x = state.links[leg.sole_link].pose.translation.vector.x;
        let lever = 0.5 * weight * (knee_x - sole_x).abs();
        eprintln!(
            "{foot:?} knee: {:.2} N m (hanging {:.2} N m), half weight x lever {lever:.2} N m",
            tau[j], hanging[j]
        );
        assert!(hanging[j].abs() < 5.0, "hanging knee {} N m", hanging[j]);
        assert!(
            (tau[j].abs() - lever).abs() < 0.25 * lever,
            "knee {} N m vs {lever} N m",
            tau[j]
        );
    }
}

/// Single support on the left foot in a static pose: the swing leg keeps its RNEA torques
/// exactly, the stance leg's change, and every torque balances its parent side.
#[test]
fn in_single_support_only_the_stance_legs_torques_change() {
    let h = hrp2();
    let (state, mut tau, wrench) = half_sitting_at_rest(&h, 0.01, 0.05);
    let n = h.model.dof();
    let hanging = tau.clone();
    let links = [sole_links(&h.model)[0], None];
    let shares = h.model.distribute_contact_wrench(&state, &wrench, links);
    assert_eq!(shares, [Some(wrench), None]);
    h.model
        .apply_contact_wrenches(&state, links, &shares, &mut tau);
    let [stance, swing] = [Foot::Left, Foot::Right].map(|f| h.model.leg(f).expect("legs"));
    for j in swing.q_indices {
        assert_eq!(tau[j], hanging[j], "{}", h.model.joint_names()[j]);
    }
    for j in stance.q_indices {
        eprintln!(
            "{}: {:.2} N m (hanging {:.2} N m)",
            h.model.joint_names()[j],
            tau[j],
            hanging[j]
        );
    }
    let j = knee(&h.model, Foot::Left);
    assert!(
        (tau[j] - hanging[j]).abs() > 20.0,
        "stance knee {} N m",
        tau[j]
    );
    let balanced = parent_side_torques(&h.model, &state, links, &shares);
    for j in 0..n {
        assert!((tau[j] - balanced[j]).abs() < 1e-9, "joint {j}");
    }
}

/// The virtual work of a static pose in single support: moving the stance leg's joints by
/// `dq` (root fixed), `sum_j tau_j dq_j = dV - (f . dp_O + n_O . dtheta)` with `V` the
/// potential energy and `(dp_O, dtheta)` the displacement of the contact link (of its point at
/// the world origin), by central differences: the torques are `dV/dq - J_c^T W_c`. On HRP-2
/// (flat foot) and on HRP-2 with toes, heel lifted (the toe joint on the path).
#[test]
fn the_stance_torques_do_the_virtual_work_of_the_contact_wrench() {
    let toes_file = RobotFile::read(&robot_dir().join("hrp2-toes.toml")).expect("reads");
    let (toes_model, toes_q) = MultiBody::of_robot_file(&toes_file).expect("builds");
    let h = hrp2();
    let mut rng = Rng(5);
    for (model, q0, toe_rad) in [
        (&h.model, &h.half_sitting, 0.0),
        (&toes_model, &toes_q, 0.1),
    ] {
        let n = model.dof();
        let mut q = q0.clone();
        let leg = model.leg(Foot::Right).expect("legs");
        let mut path: Vec<usize> = leg.q_indices.to_vec();
        if let Some(toe) = leg.toe {
            q[toe.q_index] = toe.position_rad(toe_rad);
            path.push(toe.q_index);
        }
        let contact = model.contact_link(Foot::Right, toe_rad).expect("legs");
        assert_eq!(contact == leg.sole_link, toe_rad == 0.0);
        let mut state = MultiBodyState::new(model);
        let (zeros, mut tau) = (vec![0.0; n], vec![0.0; n]);
        let root = RootMotion {
            pose: Isometry3::from_parts(
                Vector3::new(0.02, -0.04, 0.63).into(),
                UnitQuaternion::from_euler_angles(0.02, -0.03, 0.1),
            ),
            ..RootMotion::at_rest(Isometry3::identity())
        };
        let wrench = model.inverse_dynamics(&root, &q, &zeros, &zeros, &mut state, &mut tau);
        let links = [None, Some(contact)];
        let shares = model.distribute_contact_wrench(&state, &wrench, links);
        model.apply_contact_wrenches(&state, links, &shares, &mut tau);
        let step = 1e-6;
        for _ in 0..5 {
            let dq: Vec<f64> = path.iter().map(|_| rng.uniform(-1.0, 1.0)).collect();
            let mut at = |sign: f64| {
                let mut moved = q.clone();
                for (j, d) in path.iter().zip(&dq) {
                    moved[*j] += sign * step * d;
                }
                model.forward_kinematics(&root.pose, &moved, &mut state);
                let potential = model.mass_kg() * GRAVITY_M_S2 * model.com_m(&state).z;
                (potential, state.links[contact].pose)
            };
            let ((v_up, up), (v_down, down)) = (at(1.0), at(-1.0));
            let dtheta = (up.rotation * down.rotation.inverse()).scaled_axis();
            let p = 0.5 * (up.translation.vector + down.translation.vector);
            let dp_origin = up.translation.vector - down.translation.vector - dtheta.cross(&p);
            let work = wrench.force_n.dot(&dp_origin) + wrench.moment_n_m.dot(&dtheta);
            // Both sides as powers (divided by the step 2 h), N m per unit of dq.
            let got: f64 = path.iter().zip(&dq).map(|(j, d)| tau[*j] * d).sum();
            let expected = (v_up - v_down - work) / (2.0 * step);
            eprintln!("toe {toe_rad}: tau . dq {got:.9} W, (dV - W . dx) / dt {expected:.9} W");
            assert!(
                (got - expected).abs() < 1e-6 * (1.0 + expected.abs()),
                "toe {toe_rad}: {got} vs {expected}"
            );
        }
    }
}

/// The double-support split follows the CoP: the CoM over one sole puts (nearly) all the
/// weight on it, and a robot pressing nothing is split in halves.
#[test]
fn the_double_support_split_follows_the_cop() {
    let h = hrp2();
    let (state, _, wrench) = half_sitting_at_rest(&h, 0.0, 0.0);
    let links = sole_links(&h.model);
    let left_sole = state.links[links[0].expect("legs")].pose.translation.vector;
    // The same weight with its CoP moved onto the left sole (beyond it: clamped).
    for (shift_y, alpha_left) in [(left_sole.y, 1.0), (2.0 * left_sole.y, 1.0), (0.0, 0.5)] {
        let mut moved = wrench;
        moved.moment_n_m += Vector3::new(0.0, shift_y, 0.0).cross(&wrench.force_n);
        let cop = moved.cop_m(0.0).expect("pressure");
        let shares = h.model.distribute_contact_wrench(&state, &moved, links);
        let left = shares[0].expect("left share");
        assert!(
            (left.force_n.z - alpha_left * wrench.force_n.z).abs() < 1e-6 * wrench.force_n.z,
            "CoP {cop:?}: left {} N",
            left.force_n.z
        );
    }
    let floating = Wrench {
        force_n: Vector3::new(0.0, 0.0, -1.0),
        moment_n_m: Vector3::zeros(),
    };
    let shares = h.model.distribute_contact_wrench(&state, &floating, links);
    assert_eq!(shares[0].expect("left").force_n, 0.5 * floating.force_n);
}

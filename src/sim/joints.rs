//! The joint trajectories of a run on the multi-body plant: the leg angles the whole robot
//! took for each reference and the inverse-dynamics torques of its motion, recorded tick by
//! tick and written as `joints.csv` and `torques.csv` (one column per joint, the URDF's
//! names; `docs/formats.md`), and the energy criteria (3.18)-(3.19) of the torques.

use std::fmt::Write as _;

use crate::fake_robot::{Followed, WholeBody};
use crate::multibody::EnergyCriteria;

/// Joint positions and torques, one row per tick.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointTrajectory {
    /// The movable joints, in the URDF's order: the columns.
    pub names: Vec<String>,
    /// The columns of the feet's toe joints (none without toes).
    pub toe_joints: Vec<usize>,
    /// Time of each position row, seconds.
    pub t_s: Vec<f64>,
    /// Joint positions, radians, row after row (`names.len()` per row).
    pub positions_rad: Vec<f64>,
    /// Whether the legs realized the reference of each position row (else its positions are
    /// the last realized ones).
    pub realized: Vec<bool>,
    /// The multi-body gap in force after each position row's tick (realized minus point-mass
    /// CoP of the tick before), metres.
    pub gap_m: Vec<[f64; 2]>,
    /// Time of each torque row, seconds: the follower differentiates across the next tick,
    /// so a tick's torques come one tick later, and the first two ticks have none.
    pub torque_t_s: Vec<f64>,
    /// Joint torques, N m, row after row.
    pub torques_n_m: Vec<f64>,
    /// Joint velocities of the torque rows' ticks, rad/s, row after row.
    pub velocities_rad_s: Vec<f64>,
}

impl JointTrajectory {
    /// An empty trajectory with the joints of `whole_body`.
    pub fn of(whole_body: &WholeBody) -> Self {
        Self {
            names: whole_body.joint_names().to_vec(),
            toe_joints: whole_body.toe_joints(),
            ..Self::default()
        }
    }

    /// Records the tick at `t_s` from `whole_body` after its step (period `dt_s`).
    pub fn push(&mut self, t_s: f64, dt_s: f64, whole_body: &WholeBody) {
        let followed = whole_body.last_followed();
        self.t_s.push(t_s);
        self.positions_rad
            .extend_from_slice(whole_body.joint_positions_rad());
        self.realized
            .push(matches!(followed, Followed::Realized(_)));
        let gap = whole_body.gap_m();
        self.gap_m.push([gap.x, gap.y]);
        if let Followed::Realized(Some(_)) = followed {
            self.torque_t_s.push(t_s - dt_s);
            self.torques_n_m
                .extend_from_slice(whole_body.joint_torques_n_m());
            self.velocities_rad_s
                .extend_from_slice(whole_body.joint_velocities_rad_s());
        }
    }

    /// The energy criteria (3.18)-(3.19) over the torque rows, each held for `dt_s` (the
    /// control period): the ticks whose reference the legs realized.
    pub fn energy(&self, dt_s: f64) -> EnergyCriteria {
        self.energy_except(dt_s, &[])
    }

    /// [`JointTrajectory::energy`] of the joints other than the toes (all of them without
    /// toes), with their peak |torque|.
    pub fn energy_without_toes(&self, dt_s: f64) -> EnergyCriteria {
        self.energy_except(dt_s, &self.toe_joints)
    }

    fn energy_except(&self, dt_s: f64, excluded: &[usize]) -> EnergyCriteria {
        let n = self.names.len();
        let mut energy = EnergyCriteria::default();
        if n == 0 {
            return energy;
        }
        for (torques, velocities) in self
            .torques_n_m
            .chunks_exact(n)
            .zip(self.velocities_rad_s.chunks_exact(n))
        {
            energy.add_except(torques, velocities, excluded, dt_s);
        }
        energy
    }

    /// The text of `joints.csv`: `t_s`, one column per joint (radians), `realized` (1 or 0),
    /// `gap_x`, `gap_y` (metres).
    pub fn positions_csv(&self) -> String {
        let mut s = self.header(",realized,gap_x,gap_y");
        let n = self.names.len();
        for (i, t) in self.t_s.iter().enumerate() {
            row(&mut s, *t, &self.positions_rad[i * n..(i + 1) * n]);
            let [gx, gy] = self.gap_m[i];
            let _ = writeln!(s, ",{},{gx},{gy}", u8::from(self.realized[i]));
        }
        s
    }

    /// The text of `torques.csv`: `t_s` (the tick the torques describe), one column per joint
    /// (N m).
    pub fn torques_csv(&self) -> String {
        let mut s = self.header("");
        let n = self.names.len();
        for (i, t) in self.torque_t_s.iter().enumerate() {
            row(&mut s, *t, &self.torques_n_m[i * n..(i + 1) * n]);
            s.push('\n');
        }
        s
    }

    fn header(&self, last: &str) -> String {
        let mut s = String::with_capacity((self.t_s.len() + 1) * (self.names.len() + 2) * 12);
        s.push_str("t_s");
        for name in &self.names {
            s.push(',');
            s.push_str(name);
        }
        s.push_str(last);
        s.push('\n');
        s
    }
}

fn row(s: &mut String, t_s: f64, values: &[f64]) {
    let _ = write!(s, "{t_s}");
    for v in values {
        let _ = write!(s, ",{v}");
    }
}

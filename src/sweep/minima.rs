//! The minima of the efficiency study as thesis 3.4 compares them (Fig. 3.4 and its text: "the
//! minima in the upper graph", "if the vertical oscillations have been chosen properly"): for
//! each scheme and each reference speed, the least value of each criterion over the height
//! profiles, among the realizable runs only ([`RunMetrics::realizable`]: no fall, no reference
//! the legs could not realize), with the profile and the realized speed of the run that gives
//! it. Written as `sweep_minima.csv` (columns in `docs/formats.md`), drawn in Fig. 3.4 as each
//! scheme's lower envelope.
//!
//! The bins are the grid's reference speeds, not realized-speed bins: a run's realized speed is
//! kept beside each minimum (the envelope's x in Fig. 3.4), and a scheme that cannot follow
//! its reference (the 0.35 m/s command limit) shows it as a realized speed below the bin's.

use std::fmt::Write as _;

use super::grid::Grid;
use super::parallel::RunOutcome;
use super::run::RunMetrics;

/// A criterion of [`RunMetrics`] minimized over the profiles: its CSV name and its value.
pub struct Criterion {
    /// The column stem in `sweep_minima.csv` (`min_<name>`, `<name>_profile`,
    /// `<name>_realized_speed_m_s`), the same name as its `sweep.csv` column.
    pub name: &'static str,
    /// The value of a run.
    pub of: fn(&RunMetrics) -> f64,
}

/// The criteria minimized, in column order: (3.18), (3.19), (3.18) over the joints other than
/// the toes, and the peak |torque| over those joints (thesis 3.4: "toe joints permit to lower
/// the maximal torques in other joints of the leg").
pub const CRITERIA: [Criterion; 4] = [
    Criterion {
        name: "squared_torque_n2_m2_s",
        of: |m| m.squared_torque_n2_m2_s,
    },
    Criterion {
        name: "absolute_work_j",
        of: |m| m.absolute_work_j,
    },
    Criterion {
        name: "non_toe_squared_torque_n2_m2_s",
        of: |m| m.non_toe_squared_torque_n2_m2_s,
    },
    Criterion {
        name: "peak_non_toe_torque_n_m",
        of: |m| m.peak_non_toe_torque_n_m,
    },
];

/// The least value of one criterion in one bin, and the run that gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Minimum {
    /// The criterion's value.
    pub value: f64,
    /// Index of the profile of the run.
    pub profile: usize,
    /// The realized speed of the run, m/s.
    pub realized_speed_m_s: f64,
}

/// One bin: a scheme at a reference speed.
#[derive(Debug, Clone, PartialEq)]
pub struct MinimaRow {
    /// Index of the scheme.
    pub scheme: usize,
    /// The reference speed, m/s.
    pub reference_speed_m_s: f64,
    /// How many of the bin's runs are realizable.
    pub realizable_runs: usize,
    /// The minimum of each of [`CRITERIA`], in order (`None`: no realizable run, or no finite
    /// value).
    pub minima: [Option<Minimum>; CRITERIA.len()],
}

/// The bins of `results` (any order) for `schemes` schemes and the reference speeds
/// `speeds_m_s`: scheme after scheme, in each the speeds in the given order. Ties keep the
/// first profile in `results`' order, so the rows depend only on the results.
pub fn minima(schemes: usize, speeds_m_s: &[f64], results: &[RunOutcome]) -> Vec<MinimaRow> {
    let mut rows = Vec::with_capacity(schemes * speeds_m_s.len());
    for scheme in 0..schemes {
        for &speed in speeds_m_s {
            let realizable: Vec<(usize, &RunMetrics)> = results
                .iter()
                .filter(|(run, _)| run.scheme == scheme && run.speed_m_s == speed)
                .filter_map(|(run, outcome)| {
                    outcome
                        .as_ref()
                        .ok()
                        .filter(|m| m.realizable())
                        .map(|m| (run.profile, m))
                })
                .collect();
            let minima = CRITERIA.each_ref().map(|criterion| {
                realizable
                    .iter()
                    .map(|(profile, m)| Minimum {
                        value: (criterion.of)(m),
                        profile: *profile,
                        realized_speed_m_s: m.realized_speed_m_s,
                    })
                    .filter(|m| m.value.is_finite())
                    .reduce(|best, m| if m.value < best.value { m } else { best })
            });
            rows.push(MinimaRow {
                scheme,
                reference_speed_m_s: speed,
                realizable_runs: realizable.len(),
                minima,
            });
        }
    }
    rows
}

/// The header of `sweep_minima.csv`.
pub fn minima_csv_header() -> String {
    let mut s = String::from("scheme,reference_speed_m_s,realizable_runs");
    for c in &CRITERIA {
        let _ = write!(s, ",min_{0},{0}_profile,{0}_realized_speed_m_s", c.name);
    }
    s
}

/// The text of `sweep_minima.csv` for `rows` of `grid`'s results: a bin without a minimum has
/// its value and realized speed `NaN` and its profile empty.
pub fn minima_csv(grid: &Grid, rows: &[MinimaRow]) -> String {
    let mut s = minima_csv_header();
    s.push('\n');
    for row in rows {
        let _ = write!(
            s,
            "{},{},{}",
            grid.schemes[row.scheme].name, row.reference_speed_m_s, row.realizable_runs
        );
        for minimum in &row.minima {
            match minimum {
                Some(m) => {
                    let _ = write!(
                        s,
                        ",{},{},{}",
                        m.value, grid.profiles[m.profile].name, m.realized_speed_m_s
                    );
                }
                None => s.push_str(",NaN,,NaN"),
            }
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::super::grid::RunSpec;
    use super::*;

    /// A run's figures: `e` both energies (the non-toe ones half and a tenth of it), at
    /// `realized` m/s, realizable unless `unrealizable` or `fell`.
    fn metrics(e: f64, realized: f64, unrealizable: u64, fell: bool) -> RunMetrics {
        RunMetrics {
            realized_speed_m_s: realized,
            squared_torque_n2_m2_s: e,
            absolute_work_j: 10.0 - e,
            non_toe_squared_torque_n2_m2_s: 0.5 * e,
            peak_non_toe_torque_n_m: 0.1 * e,
            integrated_s: 10.0,
            unrealizable_references: unrealizable,
            first_unrealizable: String::new(),
            realized_cop_violations: 0,
            min_realized_cop_margin_m: 0.01,
            fell_at_s: if fell { 3.0 } else { f64::NAN },
            qp_failures: 0,
            reachability_relaxed: 0,
            steps: 10,
            touchdown_lead_com_m: 0.1,
            touchdown_lead_cop_m: 0.2,
        }
    }

    fn run(scheme: usize, profile: usize, speed_m_s: f64, m: RunMetrics) -> RunOutcome {
        (
            RunSpec {
                scheme,
                profile,
                speed_m_s,
            },
            Ok(m),
        )
    }

    /// Two schemes, three profiles, two speeds, by hand: the minimum of each criterion over
    /// the realizable runs only (a fall, an unrealizable reference and a run that could not
    /// start are left out, however low their energy), with the profile and the realized
    /// speed of the run that gives it; a bin with no realizable run has none.
    #[test]
    fn the_minima_are_over_the_realizable_runs_of_each_bin() {
        let results = vec![
            // Scheme 0 at 0.1: profile 1 is the least (3.18), profile 2 would be lower but fell.
            run(0, 0, 0.1, metrics(5.0, 0.09, 0, false)),
            run(0, 1, 0.1, metrics(3.0, 0.11, 0, false)),
            run(0, 2, 0.1, metrics(1.0, 0.10, 0, true)),
            // Scheme 0 at 0.3: profile 0 unrealizable, profile 1 could not start, profile 2.
            run(0, 0, 0.3, metrics(0.5, 0.30, 4, false)),
            (
                RunSpec {
                    scheme: 0,
                    profile: 1,
                    speed_m_s: 0.3,
                },
                Err("refused".into()),
            ),
            run(0, 2, 0.3, metrics(7.0, 0.28, 0, false)),
            // Scheme 1 at 0.1: nothing realizable; at 0.3 a tie keeps the first profile.
            run(1, 0, 0.1, metrics(2.0, 0.1, 1, false)),
            run(1, 1, 0.1, metrics(2.0, 0.1, 0, true)),
            run(1, 0, 0.3, metrics(4.0, 0.31, 0, false)),
            run(1, 1, 0.3, metrics(4.0, 0.29, 0, false)),
        ];
        let rows = minima(2, &[0.1, 0.3], &results);
        let keys: Vec<(usize, f64, usize)> = rows
            .iter()
            .map(|r| (r.scheme, r.reference_speed_m_s, r.realizable_runs))
            .collect();
        assert_eq!(keys, [(0, 0.1, 2), (0, 0.3, 1), (1, 0.1, 0), (1, 0.3, 2)]);
        let at = |row: usize, criterion: usize| rows[row].minima[criterion];
        let least = |value, profile, realized_speed_m_s| {
            Some(Minimum {
                value,
                profile,
                realized_speed_m_s,
            })
        };
        // (3.18) and its non-toe part and peak follow the same run; (3.19) = 10 - e is least
        // at the highest e.
        assert_eq!(at(0, 0), least(3.0, 1, 0.11));
        assert_eq!(at(0, 1), least(5.0, 0, 0.09));
        assert_eq!(at(0, 2), least(1.5, 1, 0.11));
        assert_eq!(at(0, 3), least(0.1 * 3.0, 1, 0.11));
        assert_eq!(at(1, 0), least(7.0, 2, 0.28));
        assert_eq!(rows[2].minima, [None; CRITERIA.len()]);
        assert_eq!(at(3, 0), least(4.0, 0, 0.31));
        assert_eq!(at(3, 1), least(6.0, 0, 0.31));
        // The order of the results does not matter but for ties.
        let mut reversed = results.clone();
        reversed.reverse();
        let again = minima(2, &[0.1, 0.3], &reversed);
        for (a, b) in rows.iter().zip(&again).filter(|(a, _)| a.scheme == 0) {
            assert_eq!(a, b);
        }
    }

    /// A criterion that is NaN on every realizable run (a walk without toes has its non-toe
    /// figures, but a run that never measured one) gives no minimum rather than NaN.
    #[test]
    fn a_non_finite_value_is_no_minimum() {
        let mut m = metrics(3.0, 0.1, 0, false);
        m.peak_non_toe_torque_n_m = f64::NAN;
        let rows = minima(1, &[0.1], &[run(0, 0, 0.1, m)]);
        assert_eq!(rows[0].realizable_runs, 1);
        assert!(rows[0].minima[0].is_some());
        assert_eq!(rows[0].minima[3], None);
    }

    #[test]
    fn the_header_names_every_criterion_three_times() {
        let header = minima_csv_header();
        assert_eq!(header.split(',').count(), 3 + 3 * CRITERIA.len());
        assert!(header.contains(",min_squared_torque_n2_m2_s,squared_torque_n2_m2_s_profile,"));
        assert!(header.ends_with(",peak_non_toe_torque_n_m_realized_speed_m_s"));
    }
}

//! The last net (README, "When the layers stall"): when the stack's error has made no progress for a
//! share of the budget, the next method of the ladder takes over — the HQP under layers 2–4,
//! then the HQP alone — with what layer 2 removed back in the stack.

use crate::compile::{FallbackPlan, Resolution};

/// The method a run drives with: the script's, then each rung of the ladder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rung {
    /// The script's own resolution under layers 2–4.
    Script,
    /// The hierarchy of QPs under layers 2–4.
    HqpLayers,
    /// The hierarchy of QPs alone: layers 2–4 off; the hold rule and the QP check stay.
    Hqp,
}

impl Rung {
    /// Whether layers 2–4 (removal, push-back, look-ahead) run on this rung.
    pub fn layers(self) -> bool {
        self != Rung::Hqp
    }

    /// The method this rung resolves the stack by, in words.
    pub fn describe(self) -> &'static str {
        match self {
            Rung::Script => "the script's method",
            Rung::HqpLayers => "the hierarchy of QPs under layers 2–4",
            Rung::Hqp => "the hierarchy of QPs alone (layers 2–4 off, the hold rule and the QP check on)",
        }
    }
}

/// The rungs above the script's resolution, in order.
fn ladder(resolution: Resolution) -> &'static [Rung] {
    match resolution {
        Resolution::Paper => &[Rung::HqpLayers, Rung::Hqp],
        Resolution::HqpLayers => &[Rung::Hqp],
        Resolution::Hqp => &[],
    }
}

/// What the last net has seen: each subtask's best error so far, when the last progress
/// came, the rung.
#[derive(Clone, Debug)]
pub struct Watch {
    best: Vec<f64>,
    since: f64,
    pub rung: Rung,
}

impl Default for Watch {
    fn default() -> Watch {
        Watch { best: vec![], since: 0.0, rung: Rung::Script }
    }
}

impl Watch {
    /// Observes every subtask's error norm and tolerance (in the stack or out) at time `t`
    /// of a run whose budget lasts `budget` seconds. Progress: a subtask not yet within its
    /// tolerance gets `progress` closer than its best so far (each in its own units: a
    /// posture task that cannot reach its goal does not hide the others). Takes the next
    /// rung (`rung`) if no progress came for the window, and says why.
    pub fn observe(
        &mut self,
        plan: &FallbackPlan,
        resolution: Resolution,
        errors: &[(f64, f64)],
        t: f64,
        budget: f64,
    ) -> Option<String> {
        if self.best.len() != errors.len() {
            self.best = vec![f64::INFINITY; errors.len()];
        }
        let mut progress = false;
        for (best, &(e, tol)) in self.best.iter_mut().zip(errors) {
            if e.is_finite() && e < *best * (1.0 - plan.progress) {
                progress |= *best > tol;
                *best = e;
            }
        }
        if progress {
            self.since = t;
            return None;
        }
        let rungs = ladder(resolution);
        // How far up the ladder the run is: 0 on the script's method.
        let climbed = rungs.iter().position(|&r| r == self.rung).map_or(0, |i| i + 1);
        let share = if climbed == 0 { plan.after } else { plan.then };
        let window = share * budget;
        let rung = *rungs.get(climbed)?;
        if t - self.since < window - 1e-9 {
            return None;
        }
        let why = format!(
            "no subtask {:.0} % nearer its goal since {:.2} s ({:.2} s, {:.0} % of the budget): \
             {} takes over, what layer 2 removed back in the stack",
            100.0 * plan.progress,
            self.since,
            t - self.since,
            100.0 * share,
            rung.describe()
        );
        self.rung = rung;
        self.since = t;
        self.best.iter_mut().zip(errors).for_each(|(b, &(e, _))| *b = e);
        Some(why)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLAN: FallbackPlan = FallbackPlan { after: 0.3, then: 0.2, progress: 0.1 };

    /// A run that keeps improving never climbs; one stuck climbs after 30 % of its budget,
    /// then again after 20 % more, then never (the ladder has two rungs above the law). The
    /// posture-like second subtask, stuck at 2 from the start, does not hide the first.
    #[test]
    fn a_stuck_run_climbs_each_rung_once_after_its_window() {
        let mut w = Watch::default();
        let budget = 100.0;
        let mut climbs = vec![];
        for k in 0..=1000 {
            let t = k as f64 * 0.1;
            // the error halves every second for 10 s, then stays
            let e = if t < 10.0 { 0.5f64.powf(t) } else { 0.5f64.powi(10) };
            if w.observe(&PLAN, Resolution::Paper, &[(e, 1e-6), (2.0, 1e-3)], t, budget).is_some() {
                climbs.push((t, w.rung));
            }
        }
        let times: Vec<(f64, Rung)> = climbs.iter().map(|&(t, r)| ((t * 10.0).round() / 10.0, r)).collect();
        // the last progress (a 10 % fall) comes at 9.9 s or before
        assert_eq!(times.len(), 2, "{times:?}");
        assert!((times[0].0 - 39.9).abs() < 0.3 && times[0].1 == Rung::HqpLayers, "{times:?}");
        assert!((times[1].0 - times[0].0 - 20.0).abs() < 1e-6 && times[1].1 == Rung::Hqp, "{times:?}");
    }

    #[test]
    fn slow_creep_is_not_progress_and_the_hqp_has_no_rung_above() {
        let mut w = Watch::default();
        let mut first = None;
        for k in 0..=400 {
            let t = k as f64;
            // 1 % better every second: under the 10 % that counts as progress within 10 s
            let e = 0.99f64.powf(t);
            if w.observe(&PLAN, Resolution::HqpLayers, &[(e, 1e-3)], t, 100.0).is_some() {
                first.get_or_insert(t);
            }
        }
        // 10 % takes about 10.5 s at 1 % a second: progress every ~11 s, no climb
        assert_eq!(first, None);
        let mut w = Watch::default();
        assert!((0..=400).all(|k| w.observe(&PLAN, Resolution::Hqp, &[(1.0, 1e-3)], k as f64, 100.0).is_none()));
    }

    /// A subtask within its tolerance makes no progress by falling further: the run whose
    /// only moving subtask has converged while another is stuck climbs.
    #[test]
    fn a_converged_subtask_falling_further_is_not_progress() {
        let mut w = Watch::default();
        let climbed = (0..=400).find(|&k| {
            let t = k as f64;
            let done = 1e-4 * 0.5f64.powf(t); // under its tolerance 1e-3 from the start
            w.observe(&PLAN, Resolution::Paper, &[(done, 1e-3), (0.5, 1e-3)], t, 100.0).is_some()
        });
        assert_eq!(climbed, Some(30));
    }
}

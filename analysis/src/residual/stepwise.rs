//! The selection phases of the residual analysis: forward stepwise selection, the backward
//! check, the constant-force-offset ambiguity of a wind, and the final intervals. They work
//! on one [`Search`]: the linearisation, the coefficients at which it stands and the
//! designs built there.

use super::model::{self, Effect, ExpectedSign};
use super::select::{self, Design};
use super::{
    autocorrelation_inflation, plausible, sign_check, CandidateVerdict, Linearisation, Options,
    Prepared, Selected, MAX_MOTOR_LAG_S,
};

/// The candidate coefficients the flight excites, and the effects they belong to.
pub(super) struct Candidates {
    /// (effect, parameter index) of every kept column, in column order.
    pub kept: Vec<(Effect, usize)>,
    /// The effects tried, in the order of the options, that kept at least one column.
    pub available: Vec<Effect>,
}

impl Candidates {
    /// The columns of one effect.
    pub fn columns_of(&self, effect: Effect) -> Vec<usize> {
        self.kept
            .iter()
            .enumerate()
            .filter(|(_, (e, _))| *e == effect)
            .map(|(j, _)| j)
            .collect()
    }

    /// The accepted effects' columns, their (effect, parameter index) coefficients and
    /// whether the motor lag is among them: what refinement and the intervals work on.
    pub fn chosen_of(&self, effects: &[Effect]) -> (Vec<usize>, Vec<(Effect, usize)>, bool) {
        let chosen: Vec<usize> = effects.iter().flat_map(|e| self.columns_of(*e)).collect();
        let coefficients = chosen.iter().map(|&c| self.kept[c]).collect();
        (chosen, coefficients, effects.contains(&Effect::MotorLag))
    }
}

/// The fitting and held-out designs at `theta` (robustly re-weighted), the lag search's time
/// constant and how many fitting rows the robust weights took down.
pub(super) fn designs(
    lin: &mut Linearisation,
    kept: &[(Effect, usize)],
    theta: &[f64; model::PARAMETER_COUNT],
    lag_selected: bool,
) -> (Design, Design, f64, usize) {
    let (y_f, y_h, mut cf, mut ch, tau) = lin.build(theta, kept, lag_selected, true);
    if lin.residual_delay {
        // The residual delay's column last (see `Search::nuisance`).
        cf.push(lin.residual_delay_column(0, theta));
        ch.push(lin.residual_delay_column(1, theta));
    }
    let (df, down) = lin.robust_design(0, &cf, y_f);
    let (dh, _) = lin.robust_design(1, &ch, y_h);
    (df, dh, tau, down)
}

/// The state of the selection: where the linearisation stands, what was taken, what was
/// found ambiguous, every candidate's last verdict and the remarks on the way.
pub(super) struct Search<'a> {
    pub lin: Linearisation<'a>,
    pub candidates: &'a Candidates,
    /// The fitting data (not paired): its sample interval and the sign checks' scales.
    pub fit: &'a Prepared,
    pub base: &'a multirotor::airframe::Airframe,
    pub options: &'a Options,
    pub theta: [f64; model::PARAMETER_COUNT],
    pub selected_effects: Vec<Effect>,
    pub ambiguous: Vec<Vec<Effect>>,
    pub verdicts: Vec<CandidateVerdict>,
    pub nested_notes: Vec<String>,
    pub step: usize,
    pub design_fit: Design,
    pub design_heldout: Design,
    pub lag_tau: f64,
    pub robust_downweighted: usize,
    /// Columns fitted beside every test but never selected: the residual sensor delay's
    /// (after the kept candidates) when a delay was removed. A delay estimated a fraction
    /// of a millisecond off leaves a moment and force that follow the time derivative of
    /// the predictions, which a rate-damping candidate would otherwise take.
    pub nuisance: Vec<usize>,
}

impl<'a> Search<'a> {
    /// A search at the declared model (every coefficient zero).
    pub fn new(
        mut lin: Linearisation<'a>,
        candidates: &'a Candidates,
        fit: &'a Prepared,
        base: &'a multirotor::airframe::Airframe,
        options: &'a Options,
    ) -> Self {
        let theta = [0.0; model::PARAMETER_COUNT];
        let (design_fit, design_heldout, lag_tau, robust_downweighted) =
            designs(&mut lin, &candidates.kept, &theta, false);
        let nuisance = if lin.residual_delay {
            vec![candidates.kept.len()]
        } else {
            Vec::new()
        };
        Search {
            nuisance,
            lin,
            candidates,
            fit,
            base,
            options,
            theta,
            selected_effects: Vec::new(),
            ambiguous: Vec::new(),
            verdicts: Vec::new(),
            nested_notes: Vec::new(),
            step: 0,
            design_fit,
            design_heldout,
            lag_tau,
            robust_downweighted,
        }
    }

    /// Forward stepwise selection, re-linearised at the fitted coefficients after every
    /// step.
    pub fn forward(&mut self) {
        let lag_index = Effect::MotorLag.range().start;
        loop {
            self.step += 1;
            // Columns of ambiguous groups stay in as nuisance: what they explain is not given to
            // another candidate.
            let current: Vec<usize> = self
                .selected_effects
                .iter()
                .chain(self.ambiguous.iter().flatten())
                .flat_map(|e| self.candidates.columns_of(*e))
                .chain(self.nuisance.iter().copied())
                .collect();
            let fit0 = self.design_fit.fit(&current);
            let heldout0 = self.design_heldout.rss_of(&current, &fit0.theta);
            let n = self.design_fit.effective_rows();
            let mut results = Vec::new();
            for &effect in &self.candidates.available {
                if self.selected_effects.contains(&effect)
                    || self.ambiguous.iter().any(|g| g.contains(&effect))
                {
                    continue;
                }
                let own = self.candidates.columns_of(effect);
                let trial: Vec<usize> = current.iter().chain(&own).copied().collect();
                let fit1 = self.design_fit.fit(&trial);
                let k = (fit1.rank.saturating_sub(fit0.rank)).max(1) as f64;
                // Wald test of the candidate's coefficients (the partial F-test for least
                // squares; through the instruments' covariance on paired data).
                let positions: Vec<usize> = (current.len()..trial.len()).collect();
                let (f, p) = self.design_fit.wald(&fit1, &positions, &[]);
                let delta_bic = n * (fit1.rss / fit0.rss).ln() + k * n.ln();
                let heldout1 = self.design_heldout.rss_of(&trial, &fit1.theta);
                let improvement = 1.0 - heldout1 / heldout0.max(1e-300);
                let offset = current.len();
                let (sign_ok, sign_note) = sign_check(
                    effect,
                    &own,
                    &fit1,
                    offset,
                    &self.theta,
                    self.fit,
                    self.base,
                );
                let passed = p < self.options.alpha
                    && delta_bic < 0.0
                    && improvement > self.options.heldout_min_improvement
                    && sign_ok;
                let mut note = Vec::new();
                if p >= self.options.alpha {
                    note.push(format!("F-test p = {p:.3} >= {}", self.options.alpha));
                }
                if delta_bic >= 0.0 {
                    note.push(format!("BIC rises by {delta_bic:.1}"));
                }
                if improvement <= self.options.heldout_min_improvement {
                    note.push(format!(
                        "held-out RSS changes by {:.3} % (needs a fall > {:.2} %)",
                        -100.0 * improvement,
                        100.0 * self.options.heldout_min_improvement
                    ));
                }
                if !sign_ok {
                    note.push(sign_note);
                }
                results.push(CandidateVerdict {
                    effect,
                    step: self.step,
                    f_statistic: f,
                    p_value: p,
                    delta_bic,
                    heldout_improvement: improvement,
                    sign_ok,
                    passed,
                    note: note.join("; "),
                });
            }
            let mut passing: Vec<&CandidateVerdict> = results.iter().filter(|r| r.passed).collect();
            passing.sort_by(|a, b| b.f_statistic.total_cmp(&a.f_statistic));
            for r in &results {
                self.verdicts.retain(|v| v.effect != r.effect);
                self.verdicts.push(r.clone());
            }
            let Some(mut best) = passing.first().map(|b| b.effect) else {
                break;
            };
            // Collinear passing candidates: the data cannot tell them apart when neither adds
            // significantly on top of the other. Then a nested explanation with fewer
            // coefficients is taken (the larger one's extra terms are not significant); two of
            // the same size are reported as ambiguous and neither is taken.
            let adds = |a: &[usize], on: &[usize]| -> bool {
                let base_cols: Vec<usize> = current.iter().chain(on).copied().collect();
                let both: Vec<usize> = base_cols.iter().chain(a).copied().collect();
                let (f0, f1) = (self.design_fit.fit(&base_cols), self.design_fit.fit(&both));
                let k = (f1.rank.saturating_sub(f0.rank)).max(1) as f64;
                let positions: Vec<usize> = (base_cols.len()..both.len()).collect();
                let (_, p) = self.design_fit.wald(&f1, &positions, &[]);
                let delta_bic = n * (f1.rss / f0.rss).ln() + k * n.ln();
                p < self.options.alpha && delta_bic < 0.0
            };
            let mut group = vec![best];
            for other in passing.iter().skip(1) {
                if other.effect == best {
                    continue;
                }
                let (best_columns, other_columns) = (
                    self.candidates.columns_of(best),
                    self.candidates.columns_of(other.effect),
                );
                let rho =
                    self.design_fit
                        .canonical_correlation(&best_columns, &other_columns, &current);
                if rho <= self.options.collinearity_threshold || adds(&best_columns, &other_columns)
                {
                    continue;
                }
                let other_adds = adds(&other_columns, &best_columns);
                if other_adds && group.len() == 1 {
                    // The other explains all that the best does (the best adds nothing on top of
                    // it) and significantly more: it encompasses the best, and is taken instead
                    // (e.g. a per-rotor thrust imbalance against a centre-of-mass offset, whose
                    // torque is the imbalance's at equal rotor speeds).
                    self.nested_notes.push(format!(
                        "{} and {} are collinear (canonical correlation {rho:.3}); {} adds nothing significant on top of {}, which adds significantly on top of it, so {} is taken",
                        best.name(), other.effect.name(), best.name(), other.effect.name(), other.effect.name()
                    ));
                    best = other.effect;
                    group[0] = best;
                    continue;
                }
                if !other_adds && other_columns.len() != best_columns.len() {
                    let smaller = if other_columns.len() < best_columns.len() {
                        other.effect
                    } else {
                        best
                    };
                    let larger = if smaller == best { other.effect } else { best };
                    self.nested_notes.push(format!(
                        "{} and {} explain the same residual (canonical correlation {rho:.3}); the extra terms of {} are not significant, so the smaller {} is taken",
                        best.name(), other.effect.name(), larger.name(), smaller.name()
                    ));
                    best = smaller;
                    if group.len() == 1 {
                        group[0] = best;
                    }
                    continue;
                }
                group.push(other.effect);
            }
            if group.len() > 1 {
                self.ambiguous.push(group);
                continue;
            }
            self.selected_effects.push(best);
            // Gauss-Newton on the accepted coefficients through the full model, then every
            // candidate column again at the new point.
            let (_, coefficients, lag_selected) = self.candidates.chosen_of(&self.selected_effects);
            if best == Effect::MotorLag {
                self.theta[lag_index] = self.lag_tau;
            }
            if let Some(rejected) = self.lin.refine(
                &mut self.theta,
                &coefficients,
                lag_selected,
                self.options.gauss_newton_iterations,
            ) {
                self.nested_notes.push(rejected.note());
            }
            (
                self.design_fit,
                self.design_heldout,
                self.lag_tau,
                self.robust_downweighted,
            ) = designs(
                &mut self.lin,
                &self.candidates.kept,
                &self.theta,
                lag_selected,
            );
        }
    }

    /// Backward check: an effect taken early can become redundant once later ones are in
    /// (e.g. a thrust-coefficient error standing in for a mass error until the mass error is
    /// taken). Drops the weakest effect that no longer passes the partial F-test and BIC in
    /// the full set, re-fits the rest, and repeats.
    pub fn backward(&mut self) {
        loop {
            let n = self.design_fit.effective_rows();
            let all: Vec<usize> = self
                .selected_effects
                .iter()
                .flat_map(|e| self.candidates.columns_of(*e))
                .chain(self.nuisance.iter().copied())
                .collect();
            let full = self.design_fit.fit(&all);
            let inflation = if all.len() == self.nuisance.len() {
                1.0
            } else {
                autocorrelation_inflation(&self.design_fit.residual(&all, &full.theta), 6)
            };
            let t_full = select::t_975((n - full.rank as f64).max(1.0));
            let mut insignificant: Option<Effect> = None;
            let mut weakest: Option<(Effect, f64)> = None;
            let dt = self.fit.segments.first().map_or(0.0, |s| s.dt_s);
            for &effect in &self.selected_effects {
                // Refinement can carry a coefficient out of its physical range (a lag that
                // collapses to zero, a drag that turns negative): such an effect is dropped first.
                let values = &self.theta[effect.range()];
                let unphysical = match effect {
                    Effect::MotorLag => values[0] <= dt || values[0] > MAX_MOTOR_LAG_S,
                    _ if effect.expected_sign() == ExpectedSign::Positive => {
                        values.iter().all(|v| *v <= 0.0)
                    }
                    _ => !plausible(effect, values),
                };
                if unphysical {
                    weakest = Some((effect, f64::NEG_INFINITY));
                    break;
                }
                let own = self.candidates.columns_of(effect);
                // The intervals the report will give (the same fit, inflation and quantile as
                // below): an effect none of whose coefficients is significant is dropped next.
                let significant = all.iter().enumerate().any(|(j, c)| {
                    own.contains(c) && {
                        let value = self.theta[self.candidates.kept[*c].1] + full.theta[j];
                        let half = t_full * (full.covariance[(j, j)] * inflation).max(0.0).sqrt();
                        if effect == Effect::MotorLag {
                            value - half > dt
                        } else {
                            value.abs() > half
                        }
                    }
                });
                if !significant {
                    weakest = Some((effect, f64::NEG_INFINITY));
                    insignificant = Some(effect);
                    break;
                }
                let rest: Vec<usize> = all.iter().copied().filter(|c| !own.contains(c)).collect();
                // Without the effect: its present contribution (linearised) goes back into the
                // target, and the others are re-fitted.
                let values: Vec<f64> = own
                    .iter()
                    .map(|&c| self.theta[self.candidates.kept[c].1])
                    .collect();
                let reduced = self.design_fit.fit_with_added(&rest, &own, &values);
                let k = (full.rank.saturating_sub(reduced.rank)).max(1) as f64;
                // Wald test of the effect's whole coefficients (linearisation point plus the
                // increment) in the full set.
                let positions: Vec<usize> = all
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| own.contains(c))
                    .map(|(j, _)| j)
                    .collect();
                let at: Vec<f64> = positions
                    .iter()
                    .map(|&j| self.theta[self.candidates.kept[all[j]].1])
                    .collect();
                let (f, p) = self.design_fit.wald(&full, &positions, &at);
                let delta_bic = n * (full.rss / reduced.rss).ln() + k * n.ln();
                if (p >= self.options.alpha || delta_bic >= 0.0)
                    && weakest.is_none_or(|(_, fw)| f < fw)
                {
                    weakest = Some((effect, f));
                }
            }
            let Some((drop, f_drop)) = weakest else { break };
            self.selected_effects.retain(|e| *e != drop);
            let why = if insignificant == Some(drop) {
                "none of its coefficients' 95 % intervals excludes zero".to_string()
            } else if f_drop == f64::NEG_INFINITY {
                "its refined coefficients left the physical range".to_string()
            } else {
                format!("partial F = {f_drop:.2} or BIC no longer supports it")
            };
            self.nested_notes.push(format!(
                "{} was taken at an earlier step but is redundant or unphysical once the others are in and refined (backward check: {why}; refined coefficients {:?}): dropped",
                drop.name(),
                self.theta[drop.range()].iter().map(|v| format!("{v:.4e}")).collect::<Vec<_>>()
            ));
            for index in drop.range() {
                self.theta[index] = 0.0;
            }
            let (_, coefficients, lag_selected) = self.candidates.chosen_of(&self.selected_effects);
            if !coefficients.is_empty() {
                if let Some(rejected) = self.lin.refine(
                    &mut self.theta,
                    &coefficients,
                    lag_selected,
                    self.options.gauss_newton_iterations,
                ) {
                    self.nested_notes.push(rejected.note());
                }
            }
            // The backward check tests on the fitting rows only: no held-out design.
            (self.design_fit, _, _, self.robust_downweighted) = designs(
                &mut self.lin,
                &self.candidates.kept,
                &self.theta,
                lag_selected,
            );
        }
    }

    /// A constant wind acts only through the airspeed-dependent forces: the force it adds is
    /// a constant offset in the world frame. A bias of the velocity estimate gives the same
    /// force (the model sees only v - w), so the equation error can never separate the two;
    /// an accelerometer bias is a constant offset in the body frame, which the data separate
    /// from the wind's only when the vehicle turns (yaw, tilt) enough.
    /// Returns the text of the ambiguity when a wind was selected, and notes it.
    pub fn wind_ambiguity(&mut self) -> Option<String> {
        let wind_ambiguity = self
            .selected_effects.contains(&Effect::Wind).then(|| {
            let wind = self.candidates.columns_of(Effect::Wind);
            let imu = self.candidates.columns_of(Effect::ImuBias);
            let others: Vec<usize> = self.selected_effects
                .iter()
                .filter(|e| **e != Effect::Wind && **e != Effect::ImuBias)
                .flat_map(|e| self.candidates.columns_of(*e))
                .collect();
            let mut text = "a constant force offset in the world frame, reported as a wind; a velocity-estimate bias of the opposite sign gives the same force and cannot be separated from it by the equation error".to_string();
            if imu.is_empty() {
                text.push_str("; an accelerometer bias was not tried, so it is not excluded");
            } else {
                let rho = self.design_fit.canonical_correlation(&wind, &imu, &others);
                // Does the wind stay significant with an accelerometer bias fitted beside it?
                let cols: Vec<usize> = others.iter().chain(&imu).chain(&wind).copied().collect();
                let both = self.design_fit.fit(&cols);
                let positions: Vec<usize> = (cols.len() - wind.len()..cols.len()).collect();
                let at: Vec<f64> = wind.iter().map(|&c| self.theta[self.candidates.kept[c].1]).collect();
                let (_, p) = self.design_fit.wald(&both, &positions, &at);
                if rho > self.options.collinearity_threshold || p >= self.options.alpha {
                    text.push_str(&format!(
                        "; the data do not separate it from an accelerometer bias either (canonical correlation {rho:.3}, wind Wald p = {p:.2e} beside an accelerometer bias)"
                    ));
                } else {
                    text.push_str(&format!(
                        "; the data separate it from an accelerometer bias (canonical correlation {rho:.3}, wind Wald p = {p:.2e} beside one)"
                    ));
                }
            }
            text
        });
        if let Some(text) = &wind_ambiguity {
            self.nested_notes.push(format!("wind: {text}"));
        }
        wind_ambiguity
    }

    /// Intervals from the final linearisation (all accepted effects together).
    pub fn intervals(&self, wind_ambiguity: &Option<String>) -> Vec<Selected> {
        let mut selected = Vec::new();
        if !self.selected_effects.is_empty() {
            let (chosen, coefficients, _) = self.candidates.chosen_of(&self.selected_effects);
            // The nuisance columns after the chosen ones: positions `0..chosen.len()` stay.
            let with_nuisance: Vec<usize> = chosen.iter().chain(&self.nuisance).copied().collect();
            let mut last_fit = self.design_fit.fit(&with_nuisance);
            last_fit.covariance *= autocorrelation_inflation(
                &self.design_fit.residual(&with_nuisance, &last_fit.theta),
                6,
            );
            let dof = (self.design_fit.effective_rows() - last_fit.rank as f64).max(1.0);
            let t = select::t_975(dof);
            for &effect in &self.selected_effects {
                let verdict = self.verdicts.iter().find(|v| v.effect == effect).cloned();
                let mut coefs = Vec::new();
                let mut ci = Vec::new();
                let mut own = Vec::new();
                for (j, (e, index)) in coefficients.iter().enumerate() {
                    if *e != effect {
                        continue;
                    }
                    own.push(chosen[j]);
                    let name = effect.coefficient_names()[index - effect.range().start].to_string();
                    let half = t * last_fit.covariance[(j, j)].max(0.0).sqrt();
                    let value = self.theta[*index] + last_fit.theta[j];
                    coefs.push((name.clone(), value));
                    ci.push((name, value - half, value + half));
                }
                let others: Vec<usize> = chosen
                    .iter()
                    .copied()
                    .filter(|c| !own.contains(c))
                    .collect();
                let vif = if others.is_empty() {
                    self.design_fit.max_vif(&own)
                } else {
                    let rho = self.design_fit.canonical_correlation(&own, &others, &[]);
                    (1.0 / (1.0 - rho * rho).max(1e-12)).max(self.design_fit.max_vif(&own))
                };
                let v = verdict.unwrap();
                selected.push(Selected {
                    effect,
                    coefficients: coefs,
                    ci95: ci,
                    f_statistic: v.f_statistic,
                    p_value: v.p_value,
                    delta_bic: v.delta_bic,
                    heldout_improvement: v.heldout_improvement,
                    max_vif: vif,
                    ambiguity: (effect == Effect::Wind)
                        .then(|| wind_ambiguity.clone())
                        .flatten(),
                });
            }
        }
        selected
    }
}

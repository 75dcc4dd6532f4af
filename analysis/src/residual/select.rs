//! Weighted robust least squares on a fixed design and the statistics of forward selection.
//!
//! The design's rows are the stacked, channel-normalised (divided by the noise floor)
//! samples of the six channels; the columns are every candidate coefficient. The fits of
//! the column subsets the stepwise search tries are solved from the weighted Gram matrix
//! `X^T W X` (column-scaled, symmetric eigen-decomposition with a rank tolerance), which is
//! computed once per update of the robust (Huber) weights.
//!
//! **Errors in variables.** The columns are computed from measured rotor speeds, whose noise
//! attenuates a least-squares slope and makes a regressor that only carries that noise look
//! significant (the noise of the prediction correlates with the noise of its own derivative).
//! A design may therefore be *paired*: its rows are two stacked copies of the same samples,
//! computed from two disjoint halves of the rotor-speed samples (odd and even, the other
//! half interpolated), so their speed noise is independent. Each row's instrument is its
//! partner row in the other copy: the coefficients solve `Z^T W X theta = Z^T W y` (with
//! `Z` the partner-permuted `X`), which stays consistent when the regressors are noisy
//! because the partner's noise is independent of the row's. The weights are made equal in
//! each pair, so `Z^T W X` is symmetric and `Z^T W Z = X^T W X`; the covariance is the
//! instrumental-variables sandwich `s^2 (Z^T W X)^-1 (X^T W X) (Z^T W X)^-1`, doubled because
//! the two copies share their measurement noise (so they count as one sample, not two).

use nalgebra::{DMatrix, DVector};

/// Huber tuning constant (95 % efficiency for Gaussian errors).
pub const HUBER_K: f64 = 1.345;

/// Rows, targets and robust weights of one regression.
#[derive(Debug, Clone)]
pub struct Design {
    pub x: DMatrix<f64>,
    pub y: DVector<f64>,
    pub weights: DVector<f64>,
    gram: DMatrix<f64>,
    xty: DVector<f64>,
    yty: f64,
    /// Paired design (see the module doc): each row's partner, and the instrumented Gram
    /// `Z^T W X` and `Z^T W y`.
    partner: Option<Vec<usize>>,
    gram_iv: DMatrix<f64>,
    zty: DVector<f64>,
}

/// A subset fit.
#[derive(Debug, Clone)]
pub struct SubsetFit {
    pub columns: Vec<usize>,
    pub theta: DVector<f64>,
    /// Covariance of theta (s^2 (X^T W X)^-1).
    pub covariance: DMatrix<f64>,
    pub rss: f64,
    /// Residual variance estimate s^2 = RSS / (n - p).
    pub sigma2: f64,
    /// Numerical rank of the subset.
    pub rank: usize,
}

impl Design {
    pub fn new(x: DMatrix<f64>, y: DVector<f64>) -> Design {
        Design::paired(x, y, None)
    }

    /// A design whose rows are instrumented by their `partner` rows (see the module doc);
    /// `partner` must be an involution without fixed points over the rows.
    pub fn paired(x: DMatrix<f64>, y: DVector<f64>, partner: Option<Vec<usize>>) -> Design {
        let mut design = Design::unit_weighted(x, y, partner);
        design.update_gram();
        design
    }

    /// [`Design::paired`] with the Huber weights of the empty model's residual (`y`) already
    /// applied, and the number of rows they down-weight: the same design as `paired`
    /// followed by `reweight(&[], ..)`, with the Gram matrices computed once instead of twice.
    pub fn paired_robust(
        x: DMatrix<f64>,
        y: DVector<f64>,
        partner: Option<Vec<usize>>,
    ) -> (Design, usize) {
        let mut design = Design::unit_weighted(x, y, partner);
        let residual = design.y.clone();
        let down = design.set_weights_from_residual(&residual);
        (design, down)
    }

    /// The design with unit weights and its Gram matrices not yet computed.
    fn unit_weighted(x: DMatrix<f64>, y: DVector<f64>, partner: Option<Vec<usize>>) -> Design {
        let n = y.len();
        if let Some(p) = &partner {
            assert_eq!(p.len(), n, "one partner per row");
            debug_assert!(p.iter().enumerate().all(|(i, &j)| j != i && p[j] == i));
        }
        Design {
            gram: DMatrix::zeros(x.ncols(), x.ncols()),
            xty: DVector::zeros(x.ncols()),
            yty: 0.0,
            gram_iv: DMatrix::zeros(0, 0),
            zty: DVector::zeros(0),
            partner,
            x,
            y,
            weights: DVector::from_element(n, 1.0),
        }
    }

    pub fn partner(&self) -> Option<&[usize]> {
        self.partner.as_deref()
    }

    pub fn rows(&self) -> usize {
        self.y.len()
    }

    /// Sum of the robust weights (the effective number of rows; a paired design's two
    /// copies of a sample count once).
    pub fn effective_rows(&self) -> f64 {
        if self.partner.is_some() {
            0.5 * self.weights.sum()
        } else {
            self.weights.sum()
        }
    }

    /// Recomputes the Gram matrix after the weights were set directly.
    pub fn refresh(&mut self) {
        self.update_gram();
    }

    fn update_gram(&mut self) {
        if let Some(partner) = &self.partner {
            // Equal weights in each pair: the smaller of the two.
            let w = self.weights.clone();
            for (i, &j) in partner.iter().enumerate() {
                self.weights[i] = w[i].min(w[j]);
            }
        }
        // One blocked matrix product gives every weighted cross product of the columns and
        // the target: the rows of `[X y]`, scaled by the square root of their weight, times
        // themselves. On a paired design the rows come in pairs `(a, b)` of equal weight
        // `w`, whose sums and differences `u = x_a + x_b`, `d = x_a - x_b` (scaled by
        // `sqrt(w / 2)`) give both Grams from half as many rows each:
        // `x_a x_a^T + x_b x_b^T = (u u^T + d d^T) / 2` and
        // `x_b x_a^T + x_a x_b^T = (u u^T - d d^T) / 2`.
        let (n, p) = (self.x.nrows(), self.x.ncols());
        let data = self.x.as_slice();
        let (w, y) = (self.weights.as_slice(), self.y.as_slice());
        let entry = |k: usize, j: usize| if j < p { data[j * n + k] } else { y[k] };
        let product = |m: &DMatrix<f64>| -> DMatrix<f64> { transpose_product(m) };
        let (plain, instrumented) = match &self.partner {
            Some(partner) => {
                let pairs: Vec<(usize, usize)> = partner
                    .iter()
                    .enumerate()
                    .filter(|(a, b)| a < b)
                    .map(|(a, &b)| (a, b))
                    .collect();
                let half = pairs.len();
                let mut sums = DMatrix::zeros(half, p + 1);
                let mut differences = DMatrix::zeros(half, p + 1);
                for j in 0..=p {
                    let (mut su, mut sd) = (sums.column_mut(j), differences.column_mut(j));
                    for (&(a, b), (u, d)) in pairs.iter().zip(su.iter_mut().zip(sd.iter_mut())) {
                        let scale = (0.5 * w[a]).sqrt();
                        let (xa, xb) = (entry(a, j), entry(b, j));
                        *u = scale * (xa + xb);
                        *d = scale * (xa - xb);
                    }
                }
                let (su, sd) = (product(&sums), product(&differences));
                (&su + &sd, Some(&su - &sd))
            }
            None => {
                let mut scaled = DMatrix::zeros(n, p + 1);
                for j in 0..=p {
                    for (k, o) in scaled.column_mut(j).iter_mut().enumerate() {
                        *o = w[k].sqrt() * entry(k, j);
                    }
                }
                (product(&scaled), None)
            }
        };
        // The products are symmetric up to rounding: the upper triangle is taken.
        let symmetric = |m: &DMatrix<f64>| DMatrix::from_fn(p, p, |i, j| m[(i.min(j), i.max(j))]);
        self.gram = symmetric(&plain);
        self.xty = DVector::from_fn(p, |i, _| plain[(i, p)]);
        self.yty = plain[(p, p)];
        if let Some(iv) = instrumented {
            self.gram_iv = symmetric(&iv);
            self.zty = DVector::from_fn(p, |i, _| iv[(i, p)]);
        }
    }

    /// The fit of `columns` on the target `y + sum_c theta_c x_c` (the columns `added` with
    /// the values `theta`) instead of `y`, at the same weights: the Gram matrices stay, the
    /// cross products with the target follow from them.
    pub fn fit_with_added(&self, columns: &[usize], added: &[usize], theta: &[f64]) -> SubsetFit {
        let mut xty = self.xty.clone();
        let mut zty = self.zty.clone();
        let mut yty = self.yty;
        for (&c, &t) in added.iter().zip(theta) {
            xty.axpy(t, &self.gram.column(c), 1.0);
            if self.partner.is_some() {
                zty.axpy(t, &self.gram_iv.column(c), 1.0);
            }
            yty += 2.0 * t * self.xty[c];
            for (&e, &u) in added.iter().zip(theta) {
                yty += t * u * self.gram[(c, e)];
            }
        }
        self.fit_on(columns, &xty, &zty, yty)
    }

    /// Residual of a subset fit at every row.
    pub fn residual(&self, columns: &[usize], theta: &DVector<f64>) -> DVector<f64> {
        let mut r = self.y.clone();
        for (j, &c) in columns.iter().enumerate() {
            r.axpy(-theta[j], &self.x.column(c), 1.0);
        }
        r
    }

    /// Huber weights from the residual of a subset fit; returns the number of rows
    /// down-weighted (beyond `HUBER_K` robust standard deviations).
    pub fn reweight(&mut self, columns: &[usize], theta: &DVector<f64>) -> usize {
        let r = self.residual(columns, theta);
        self.set_weights_from_residual(&r)
    }

    pub fn set_weights_from_residual(&mut self, r: &DVector<f64>) -> usize {
        let mut abs: Vec<f64> = r.iter().map(|v| v.abs()).collect();
        let scale = (1.4826 * crate::flight_log::median(&mut abs)).max(1e-300);
        let mut down = 0;
        for (w, v) in self.weights.iter_mut().zip(r.iter()) {
            let u = v.abs() / scale;
            *w = if u <= HUBER_K {
                1.0
            } else {
                down += 1;
                HUBER_K / u
            };
        }
        self.update_gram();
        down
    }

    /// Weighted RSS of the empty model.
    pub fn rss_null(&self) -> f64 {
        self.yty
    }

    /// Weighted least squares on a subset of the columns (instrumental variables for a
    /// paired design, see the module doc).
    pub fn fit(&self, columns: &[usize]) -> SubsetFit {
        self.fit_on(columns, &self.xty, &self.zty, self.yty)
    }

    /// [`Design::fit`] with the target's cross products given.
    fn fit_on(
        &self,
        columns: &[usize],
        xty: &DVector<f64>,
        zty: &DVector<f64>,
        yty: f64,
    ) -> SubsetFit {
        let p = columns.len();
        let n = self.effective_rows();
        if p == 0 {
            return SubsetFit {
                columns: vec![],
                theta: DVector::zeros(0),
                covariance: DMatrix::zeros(0, 0),
                rss: yty,
                sigma2: yty / n.max(1.0),
                rank: 0,
            };
        }
        let g = DMatrix::from_fn(p, p, |i, j| self.gram[(columns[i], columns[j])]);
        let b = DVector::from_fn(p, |i, _| xty[columns[i]]);
        let scale = DVector::from_fn(p, |i, _| g[(i, i)].max(1e-300).sqrt().recip());
        let paired = self.partner.is_some();
        let (a, rhs) = if paired {
            (
                DMatrix::from_fn(p, p, |i, j| self.gram_iv[(columns[i], columns[j])]),
                DVector::from_fn(p, |i, _| zty[columns[i]]),
            )
        } else {
            (g.clone(), b.clone())
        };
        let scaled = DMatrix::from_fn(p, p, |i, j| a[(i, j)] * scale[i] * scale[j]);
        let eigen = scaled.symmetric_eigen();
        // The instrumented Gram is indefinite in directions that only the noise spans: the
        // rank counts the directions whose eigenvalue is not negligible in magnitude.
        let largest = eigen.eigenvalues.amax().max(1e-300);
        let tolerance = if paired { 1e-8 } else { 1e-10 };
        let mut inverse = DMatrix::zeros(p, p);
        let mut rank = 0;
        for k in 0..p {
            let lambda = eigen.eigenvalues[k];
            if lambda.abs() > largest * tolerance {
                rank += 1;
                let v = eigen.eigenvectors.column(k);
                inverse += (v * v.transpose()) / lambda;
            }
        }
        // Back to the unscaled coefficients.
        let inverse = DMatrix::from_fn(p, p, |i, j| inverse[(i, j)] * scale[i] * scale[j]);
        let theta = &inverse * &rhs;
        let rss = (yty - 2.0 * theta.dot(&b) + (theta.transpose() * &g * &theta)[(0, 0)]).max(0.0);
        let (sigma2, covariance) = if paired {
            let sigma2 = rss / (self.weights.sum() - rank as f64).max(1.0);
            (sigma2, &inverse * &g * &inverse * (2.0 * sigma2))
        } else {
            let sigma2 = rss / (n - rank as f64).max(1.0);
            (sigma2, inverse * sigma2)
        };
        SubsetFit {
            columns: columns.to_vec(),
            covariance,
            theta,
            rss,
            sigma2,
            rank,
        }
    }

    /// Wald statistic (divided by the number of coefficients, so F-distributed with that
    /// many and the residual's degrees of freedom under the null) of the coefficients at
    /// `positions` of a subset fit, shifted by `offset` (the value the columns were
    /// linearised at; zeros to test the increment), and its p-value.
    pub fn wald(&self, fit: &SubsetFit, positions: &[usize], offset: &[f64]) -> (f64, f64) {
        let k = positions.len();
        if k == 0 {
            return (0.0, 1.0);
        }
        let cov = DMatrix::from_fn(k, k, |a, b| fit.covariance[(positions[a], positions[b])]);
        let th = DVector::from_fn(k, |a, _| {
            fit.theta[positions[a]] + offset.get(a).copied().unwrap_or(0.0)
        });
        let d = DVector::from_fn(k, |i, _| cov[(i, i)].max(1e-300).sqrt().recip());
        let scaled = DMatrix::from_fn(k, k, |i, j| cov[(i, j)] * d[i] * d[j]);
        let eigen = scaled.symmetric_eigen();
        let largest = eigen.eigenvalues.max().max(1e-300);
        let z = DVector::from_fn(k, |i, _| th[i] * d[i]);
        let (mut statistic, mut rank) = (0.0, 0usize);
        for e in 0..k {
            let lambda = eigen.eigenvalues[e];
            if lambda > largest * 1e-10 {
                let projection = eigen.eigenvectors.column(e).dot(&z);
                statistic += projection * projection / lambda;
                rank += 1;
            }
        }
        let rank = rank.max(1) as f64;
        let f = statistic / rank;
        let dof = (self.effective_rows() - fit.rank as f64).max(1.0);
        (f, f_p_value(f, rank, dof))
    }

    /// Weighted RSS of fixed coefficients (for the held-out rows).
    pub fn rss_of(&self, columns: &[usize], theta: &DVector<f64>) -> f64 {
        let p = columns.len();
        if p == 0 {
            return self.yty;
        }
        let g = DMatrix::from_fn(p, p, |i, j| self.gram[(columns[i], columns[j])]);
        let b = DVector::from_fn(p, |i, _| self.xty[columns[i]]);
        (self.yty - 2.0 * theta.dot(&b) + (theta.transpose() * &g * theta)[(0, 0)]).max(0.0)
    }

    /// Largest canonical correlation between the column sets `a` and `b` after removing what
    /// the columns `given` explain (1 = the two candidates cannot be told apart).
    pub fn canonical_correlation(&self, a: &[usize], b: &[usize], given: &[usize]) -> f64 {
        let all: Vec<usize> = a.iter().chain(b).copied().collect();
        let m = all.len();
        let mut g = DMatrix::from_fn(m, m, |i, j| self.gram[(all[i], all[j])]);
        if !given.is_empty() {
            let s = given.len();
            let gss = DMatrix::from_fn(s, s, |i, j| self.gram[(given[i], given[j])]);
            let gus = DMatrix::from_fn(m, s, |i, j| self.gram[(all[i], given[j])]);
            if let Some(inv) = pseudo_inverse(&gss) {
                g -= &gus * inv * gus.transpose();
            }
        }
        let d = DVector::from_fn(m, |i, _| g[(i, i)].max(1e-300).sqrt().recip());
        let r = DMatrix::from_fn(m, m, |i, j| g[(i, j)] * d[i] * d[j]);
        let na = a.len();
        let raa = r.view((0, 0), (na, na)).into_owned();
        let rbb = r.view((na, na), (m - na, m - na)).into_owned();
        let rab = r.view((0, na), (na, m - na)).into_owned();
        let (Some(ia), Some(ib)) = (inverse_sqrt(&raa), inverse_sqrt(&rbb)) else {
            return 1.0;
        };
        let k = ia * rab * ib;
        k.singular_values().max().min(1.0)
    }

    /// Largest variance inflation factor of the columns among themselves (scaled Gram).
    pub fn max_vif(&self, columns: &[usize]) -> f64 {
        let p = columns.len();
        if p < 2 {
            return 1.0;
        }
        let g = DMatrix::from_fn(p, p, |i, j| self.gram[(columns[i], columns[j])]);
        let d = DVector::from_fn(p, |i, _| g[(i, i)].max(1e-300).sqrt().recip());
        let r = DMatrix::from_fn(p, p, |i, j| g[(i, j)] * d[i] * d[j]);
        match r.try_inverse() {
            Some(inv) => (0..p).map(|i| inv[(i, i)]).fold(1.0, f64::max),
            None => f64::INFINITY,
        }
    }
}

/// `m^T m`: for a large `m` one blocked product (`matrixmultiply`) on a transposed view of
/// the same storage; nalgebra takes its other paths only for small matrices, which do not
/// accept such a view (they read it as contiguous), so a small `m` goes by `tr_mul`.
pub fn transpose_product(m: &DMatrix<f64>) -> DMatrix<f64> {
    let (rows, columns) = m.shape();
    // nalgebra's `gemm` hands over to `matrixmultiply` above this size in every dimension.
    const BLOCKED_ABOVE: usize = 5;
    if rows <= BLOCKED_ABOVE || columns <= BLOCKED_ABOVE {
        return m.tr_mul(m);
    }
    let transposed =
        nalgebra::DMatrixView::from_slice_with_strides(m.as_slice(), columns, rows, rows, 1);
    transposed * m
}

fn pseudo_inverse(m: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    m.clone().pseudo_inverse(1e-12 * m.amax().max(1e-300)).ok()
}

fn inverse_sqrt(m: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let eigen = m.clone().symmetric_eigen();
    let largest = eigen.eigenvalues.max();
    if largest <= 0.0 {
        return None;
    }
    let p = m.nrows();
    let mut out = DMatrix::zeros(p, p);
    for k in 0..p {
        let lambda = eigen.eigenvalues[k];
        if lambda > largest * 1e-10 {
            let v = eigen.eigenvectors.column(k);
            out += (v * v.transpose()) / lambda.sqrt();
        } else {
            return None;
        }
    }
    Some(out)
}

/// Upper quantile of the F distribution.
pub fn f_p_value(f: f64, d1: f64, d2: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, FisherSnedecor};
    if !f.is_finite() || f <= 0.0 {
        return 1.0;
    }
    FisherSnedecor::new(d1, d2.max(1.0))
        .map(|d| d.sf(f))
        .unwrap_or(1.0)
}

/// Two-sided 95 % quantile of Student's t.
pub fn t_975(dof: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    StudentsT::new(0.0, 1.0, dof.max(1.0))
        .map(|d| d.inverse_cdf(0.975))
        .unwrap_or(1.96)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The robust constructor is `paired` followed by the empty model's Huber reweighting,
    /// to the last bit, with and without partners (rows with outliers, so weights differ).
    #[test]
    fn paired_robust_is_paired_then_reweighted() {
        let n = 40;
        let x = DMatrix::from_fn(n, 3, |i, j| ((i * (j + 2)) as f64 * 0.7).sin());
        let y = DVector::from_fn(n, |i, _| {
            (i as f64 * 0.3).cos() + if i % 9 == 0 { 5.0 } else { 0.0 }
        });
        let partner: Vec<usize> = (0..n).map(|i| i ^ 1).collect();
        for partner in [None, Some(partner)] {
            let mut plain = Design::paired(x.clone(), y.clone(), partner.clone());
            let down_plain = plain.reweight(&[], &DVector::zeros(0));
            let (robust, down) = Design::paired_robust(x.clone(), y.clone(), partner);
            assert!(down > 0 && down == down_plain);
            assert_eq!(robust.weights, plain.weights);
            assert_eq!(robust.gram, plain.gram);
            assert_eq!(robust.gram_iv, plain.gram_iv);
            assert_eq!(robust.xty, plain.xty);
            assert_eq!(robust.zty, plain.zty);
            assert_eq!(robust.yty, plain.yty);
        }
    }

    /// The Gram matrices (from one blocked product of the pair sums and differences) are
    /// their definitions `sum_k w_k x_k x_k^T` and `sum_k w_k x_p(k) x_k^T`, to rounding, with
    /// unequal weights in the pairs (made equal: the smaller), with and without partners.
    #[test]
    fn grams_are_their_definitions() {
        let (n, p) = (60, 7);
        let x = DMatrix::from_fn(n, p, |i, j| {
            ((i * (j + 3)) as f64 * 0.41).sin() + 0.1 * j as f64
        });
        let y = DVector::from_fn(n, |i, _| (i as f64 * 0.23).cos());
        let partner: Vec<usize> = (0..n).map(|i| (i + n / 2) % n).collect();
        for partner in [None, Some(partner)] {
            let mut design = Design::paired(x.clone(), y.clone(), partner.clone());
            design.weights = DVector::from_fn(n, |i, _| 0.2 + (i % 5) as f64 * 0.3);
            design.refresh();
            let w = &design.weights;
            if let Some(pp) = &partner {
                assert!((0..n).all(|i| w[i] == w[pp[i]]), "equal weights in a pair");
            }
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
            for i in 0..p {
                let xty: f64 = (0..n).map(|k| w[k] * x[(k, i)] * y[k]).sum();
                assert!(close(design.xty[i], xty));
                for j in 0..p {
                    let g: f64 = (0..n).map(|k| w[k] * x[(k, i)] * x[(k, j)]).sum();
                    assert!(close(design.gram[(i, j)], g), "{i} {j}");
                    if let Some(pp) = &partner {
                        let g: f64 = (0..n).map(|k| w[k] * x[(pp[k], i)] * x[(k, j)]).sum();
                        assert!(close(design.gram_iv[(i, j)], g), "iv {i} {j}");
                    }
                }
                if let Some(pp) = &partner {
                    let zty: f64 = (0..n).map(|k| w[k] * x[(pp[k], i)] * y[k]).sum();
                    assert!(close(design.zty[i], zty));
                }
            }
            let yty: f64 = (0..n).map(|k| w[k] * y[k] * y[k]).sum();
            assert!(close(design.yty, yty));
        }
    }

    /// A fit on the target moved by some columns' contribution, from the Gram matrices alone,
    /// is the fit of a design built on that target.
    #[test]
    fn fit_with_added_is_a_fit_on_the_moved_target() {
        let (n, p) = (80, 5);
        let x = DMatrix::from_fn(n, p, |i, j| ((i * (j + 2)) as f64 * 0.29).sin());
        let y = DVector::from_fn(n, |i, _| {
            (i as f64 * 0.17).cos() + if i % 13 == 0 { 4.0 } else { 0.0 }
        });
        let partner: Vec<usize> = (0..n).map(|i| i ^ 1).collect();
        for partner in [None, Some(partner)] {
            let (design, _) = Design::paired_robust(x.clone(), y.clone(), partner.clone());
            let (added, theta) = ([1, 3], [0.7, -1.3]);
            let mut moved = y.clone();
            for (&c, &t) in added.iter().zip(&theta) {
                moved.axpy(t, &x.column(c), 1.0);
            }
            let mut rebuilt = Design::paired(x.clone(), moved, partner);
            rebuilt.weights = design.weights.clone();
            rebuilt.refresh();
            let columns = [0, 2, 4];
            let (a, b) = (
                design.fit_with_added(&columns, &added, &theta),
                rebuilt.fit(&columns),
            );
            assert!(
                (a.rss - b.rss).abs() <= 1e-10 * b.rss,
                "{} {}",
                a.rss,
                b.rss
            );
            for j in 0..columns.len() {
                assert!((a.theta[j] - b.theta[j]).abs() <= 1e-10 * (1.0 + b.theta[j].abs()));
                let (va, vb) = (a.covariance[(j, j)], b.covariance[(j, j)]);
                assert!((va - vb).abs() <= 1e-9 * vb, "{va} {vb}");
            }
        }
    }

    #[test]
    fn recovers_a_linear_model_and_its_interval() {
        let n = 2000;
        let x = DMatrix::from_fn(n, 3, |i, j| ((i * (j + 1)) as f64 * 0.37).sin());
        let noise = DVector::from_fn(n, |i, _| {
            0.1 * multirotor::imu::standard_normal(5, 0, i as u64)
        });
        let y = &x * DVector::from_vec(vec![1.0, 0.0, -2.0]) + noise;
        let design = Design::new(x, y);
        let fit = design.fit(&[0, 2]);
        for (k, truth) in [1.0, -2.0].iter().enumerate() {
            let half = 1.96 * fit.covariance[(k, k)].sqrt();
            assert!(
                (fit.theta[k] - truth).abs() < half * 1.5,
                "{} vs {truth}",
                fit.theta[k]
            );
            assert!(half < 0.02);
        }
        assert!(f_p_value(100.0, 1.0, 1000.0) < 1e-10);
        assert!((t_975(1e6) - 1.96).abs() < 1e-3);
    }

    /// A regression whose regressor is measured with noise, as two copies with independent
    /// noise (the paired design), and whose target's noise comes from the same measured
    /// input (`y = a x_true - b u_measured` with `x` the input's effect): least squares is
    /// biased, the paired (instrumental) fit is not, and its Wald test keeps its level.
    fn noisy_regression(seed: u64, slope: f64) -> (Design, Design) {
        let n = 1000;
        let normal =
            |stream: u64, i: usize| multirotor::imu::standard_normal(seed, stream, i as u64);
        let truth: Vec<f64> = (0..n).map(|i| (i as f64 * 0.05).sin()).collect();
        let noise = [0, 1].map(|h| (0..n).map(|i| 0.7 * normal(h, i)).collect::<Vec<f64>>());
        // Row i of copy h: the regressor from that copy's measured input; the target carries
        // that same measurement noise (as a prediction from noisy speeds does).
        let x = DMatrix::from_fn(2 * n, 1, |r, _| truth[r % n] + noise[r / n][r % n]);
        let y = DVector::from_fn(2 * n, |r, _| {
            slope * truth[r % n] - noise[r / n][r % n] + 0.1 * normal(7, r % n)
        });
        let partner = (0..2 * n).map(|r| (r + n) % (2 * n)).collect();
        (
            Design::new(x.clone(), y.clone()),
            Design::paired(x, y, Some(partner)),
        )
    }

    #[test]
    fn paired_design_is_consistent_under_regressor_noise() {
        let (ols, iv) = noisy_regression(11, 0.5);
        let (a, b) = (ols.fit(&[0]), iv.fit(&[0]));
        // Least squares: 0.5 var(x) - var(noise) over var(x) + var(noise), far from 0.5.
        assert!(a.theta[0] < 0.0, "least squares {}", a.theta[0]);
        let half = 1.96 * b.covariance[(0, 0)].sqrt();
        assert!((b.theta[0] - 0.5).abs() < half, "{} +- {half}", b.theta[0]);
        assert!(half < 0.2, "{half}");
        // Under the null (slope 0) the paired Wald test rejects at about its level (here at
        // 5 %, over 300 independent flights), least squares nearly always.
        let (mut rejected_iv, mut rejected_ols) = (0, 0);
        let trials = 300;
        for seed in 0..trials {
            let (ols, iv) = noisy_regression(100 + seed, 0.0);
            if iv.wald(&iv.fit(&[0]), &[0], &[]).1 < 0.05 {
                rejected_iv += 1;
            }
            if ols.wald(&ols.fit(&[0]), &[0], &[]).1 < 0.05 {
                rejected_ols += 1;
            }
        }
        println!("paired Wald rejections at 5 %: {rejected_iv} of {trials}; least squares {rejected_ols}");
        assert!(
            rejected_iv as f64
                <= 0.05 * trials as f64 + 2.0 * (0.05f64 * 0.95 * trials as f64).sqrt(),
            "{rejected_iv} of {trials}"
        );
        assert!(rejected_ols > trials * 9 / 10, "{rejected_ols} of {trials}");
    }

    #[test]
    fn canonical_correlation_sees_duplicates() {
        let n = 500;
        let x = DMatrix::from_fn(n, 3, |i, j| match j {
            0 => (i as f64 * 0.1).sin(),
            1 => 2.0 * (i as f64 * 0.1).sin() + 1e-3 * (i as f64).cos(),
            _ => (i as f64 * 0.7).cos(),
        });
        let y = DVector::from_element(n, 1.0);
        let design = Design::new(x, y);
        assert!(design.canonical_correlation(&[0], &[1], &[]) > 0.99);
        assert!(design.canonical_correlation(&[0], &[2], &[]) < 0.3);
    }
}

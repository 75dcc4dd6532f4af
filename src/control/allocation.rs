//! Control allocation from the airframe's motion matrix `E_B`.
//!
//! A control law decides a few components of the body wrench (e.g. `[Fz, Mx, My, Mz]` for a
//! quadrotor, `[Fx, Fz, Mx, My, Mz]` for the six-motor design with its pushers). The
//! allocation keeps those rows of `E_B` and solves `B W^2 = u` with the Moore-Penrose
//! pseudo-inverse of `B` — the general form of the thesis's (4-6) and (4-12), computed from
//! the rotor data. For the thesis's '+' quadrotor, `pinv(B)` is exactly (4-6).
//!
//! Rotors are unidirectional and speed-limited: `0 <= W_i^2 <= W_max,i^2`. When the
//! pseudo-inverse solution leaves these bounds the allocation *redistributes*: the rotor that
//! violates its bound most is fixed at the bound and the remaining demand is re-solved with
//! the remaining rotors (redistributed pseudo-inverse), until every rotor is inside.
//! [`Allocator::allocate_prioritised`] in addition gives up yaw first: it keeps the
//! thrust/roll/pitch (and pusher) demand exact and scales the yaw moment down to the largest
//! part that still fits (closed form: the solution is linear in the yaw scale). If even that
//! does not fit, it drops yaw, keeps the roll/pitch moments (and the pushers' force) and
//! gives up thrust — the thrust closest to the demand that fits — because a vehicle that
//! loses its attitude loses its thrust direction too; only when the moments alone do not fit
//! does it fall back to the redistributed pseudo-inverse.

use crate::airframe::Airframe;
use crate::error::ModelError;
use nalgebra::{DMatrix, DVector};

/// A component of the body wrench `[Fx, Fy, Fz, Mx, My, Mz]` (the row of `E_B`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WrenchAxis {
    Fx = 0,
    Fy = 1,
    Fz = 2,
    Mx = 3,
    My = 4,
    Mz = 5,
}

impl WrenchAxis {
    pub fn row(self) -> usize {
        self as usize
    }
}

/// The result of one allocation.
#[derive(Debug, Clone, PartialEq)]
pub struct Allocation {
    /// `W_i^2` (rad^2/s^2), each inside `[0, W_max,i^2]`.
    pub speeds_squared: Vec<f64>,
    /// The full demand (every axis) could not be met inside the rotor bounds.
    pub saturated: bool,
    /// The demand on the high-priority axes (all but yaw) could not be met.
    pub primary_saturated: bool,
    /// Part of the yaw demand that was kept (1 = all of it).
    pub yaw_scale: f64,
}

impl Allocation {
    /// Rotor speeds (rad/s).
    pub fn speeds(&self) -> Vec<f64> {
        self.speeds_squared
            .iter()
            .map(|w2| w2.max(0.0).sqrt())
            .collect()
    }
}

/// Allocation over chosen rows of an airframe's `E_B`.
#[derive(Debug, Clone)]
pub struct Allocator {
    axes: Vec<WrenchAxis>,
    /// The chosen rows of `E_B` (k x N).
    matrix: DMatrix<f64>,
    /// `pinv(matrix)` (N x k).
    pseudo_inverse: DMatrix<f64>,
    /// `W_max,i^2` in use (the present speed limits).
    upper: Vec<f64>,
    /// `W_max,i^2` of the airframe.
    rated_upper: Vec<f64>,
}

fn pseudo_inverse(matrix: &DMatrix<f64>) -> DMatrix<f64> {
    matrix
        .clone()
        .pseudo_inverse(1e-12 * matrix.amax().max(f64::MIN_POSITIVE))
        .expect("the SVD pseudo-inverse of a finite matrix exists")
}

/// Rank of a matrix after scaling every row to unit length (rows mix N and N m).
fn normalised_rank(matrix: &DMatrix<f64>) -> usize {
    let mut scaled = matrix.clone();
    for mut row in scaled.row_iter_mut() {
        let norm = row.norm();
        if norm > 0.0 {
            row /= norm;
        }
    }
    let singular = scaled.singular_values();
    let largest = singular.max();
    singular.iter().filter(|s| **s > 1e-6 * largest).count()
}

impl Allocator {
    /// Allocation over the given rows; every row must be independently controllable by the
    /// rotors (full row rank), otherwise the error names the axes.
    pub fn new(airframe: &Airframe, axes: &[WrenchAxis]) -> Result<Allocator, ModelError> {
        let full = airframe.motion_matrix();
        let mut matrix = DMatrix::zeros(axes.len(), full.ncols());
        for (k, axis) in axes.iter().enumerate() {
            matrix.set_row(k, &full.row(axis.row()));
        }
        if normalised_rank(&matrix) < axes.len() {
            return Err(ModelError::invalid(
                "allocation axes",
                format!(
                    "the rotors of `{}` cannot produce {:?} independently (E_B rows are rank deficient)",
                    airframe.name, axes
                ),
            ));
        }
        let upper: Vec<f64> = airframe
            .rotors
            .iter()
            .map(|r| r.max_speed_rad_s * r.max_speed_rad_s)
            .collect();
        Ok(Allocator {
            axes: axes.to_vec(),
            pseudo_inverse: pseudo_inverse(&matrix),
            matrix,
            rated_upper: upper.clone(),
            upper,
        })
    }

    /// Lowers the rotor speed limits (rad/s) to what the drives can reach now; limits above
    /// the airframe's `max_speed_rad_s` (and non-finite ones) leave the rated limit.
    /// The largest force (N) or moment the rotors give along `axis` with every rotor that
    /// pushes that way at its present speed limit (the others at rest).
    pub fn capacity(&self, axis: WrenchAxis) -> f64 {
        let Some(row) = self.index_of(axis) else {
            return 0.0;
        };
        (0..self.rotor_count())
            .map(|i| (self.matrix[(row, i)] * self.upper[i]).max(0.0))
            .sum()
    }

    pub fn set_speed_limits(&mut self, limits_rad_s: &[f64]) {
        for ((upper, rated), limit) in self
            .upper
            .iter_mut()
            .zip(&self.rated_upper)
            .zip(limits_rad_s)
        {
            let squared = limit * limit;
            *upper = if limit.is_finite() && *limit > 0.0 && squared < *rated {
                squared
            } else {
                *rated
            };
        }
    }

    /// The axes a vehicle can control: `[Fz, Mx, My, Mz]`, plus `Fx` when rotors thrusting
    /// along body x (pushers) make it independently controllable.
    pub fn vehicle_axes(airframe: &Airframe) -> Vec<WrenchAxis> {
        use WrenchAxis::*;
        let base = vec![Fz, Mx, My, Mz];
        let with_pushers = vec![Fx, Fz, Mx, My, Mz];
        if has_pushers(airframe) && Allocator::new(airframe, &with_pushers).is_ok() {
            with_pushers
        } else {
            base
        }
    }

    pub fn axes(&self) -> &[WrenchAxis] {
        &self.axes
    }

    /// Position of an axis in the demand vector.
    pub fn index_of(&self, axis: WrenchAxis) -> Option<usize> {
        self.axes.iter().position(|a| *a == axis)
    }

    pub fn rotor_count(&self) -> usize {
        self.matrix.ncols()
    }

    /// The chosen rows of `E_B`.
    pub fn matrix(&self) -> &DMatrix<f64> {
        &self.matrix
    }

    /// `pinv` of the chosen rows of `E_B`: the general (4-6) / (4-12).
    pub fn pseudo_inverse(&self) -> &DMatrix<f64> {
        &self.pseudo_inverse
    }

    /// The demanded components produced by squared rotor speeds (`B W^2`).
    pub fn wrench(&self, speeds_squared: &[f64]) -> Vec<f64> {
        (&self.matrix * DVector::from_column_slice(speeds_squared))
            .iter()
            .copied()
            .collect()
    }

    /// The unbounded minimum-norm solution `pinv(B) u`.
    pub fn unbounded(&self, demand: &[f64]) -> Vec<f64> {
        assert_eq!(
            demand.len(),
            self.axes.len(),
            "one demand per allocation axis"
        );
        (&self.pseudo_inverse * DVector::from_column_slice(demand))
            .iter()
            .copied()
            .collect()
    }

    fn inside(&self, x: &[f64]) -> bool {
        // A relative tolerance keeps round-off at the bound from counting as saturation.
        x.iter()
            .zip(&self.upper)
            .all(|(v, u)| *v >= -1e-12 * u && *v <= u * (1.0 + 1e-12))
    }

    fn clamp(&self, x: &mut [f64]) {
        for (v, u) in x.iter_mut().zip(&self.upper) {
            *v = v.clamp(0.0, *u);
        }
    }

    /// Redistributed pseudo-inverse: `B W^2 = u` inside the rotor bounds where possible,
    /// otherwise least squares over the rotors left free. Returns `(W^2, saturated)`.
    pub fn allocate_bounded(&self, demand: &[f64]) -> (Vec<f64>, bool) {
        let mut x = self.unbounded(demand);
        if self.inside(&x) {
            self.clamp(&mut x);
            return (x, false);
        }
        let n = self.rotor_count();
        let mut fixed: Vec<Option<f64>> = vec![None; n];
        for _ in 0..n {
            // The free rotor furthest outside its bounds (relative to its range).
            let worst = (0..n)
                .filter(|&i| fixed[i].is_none())
                .map(|i| {
                    let excess = if x[i] < 0.0 {
                        -x[i]
                    } else {
                        x[i] - self.upper[i]
                    };
                    (i, excess / self.upper[i])
                })
                .filter(|(_, excess)| *excess > 1e-12)
                .max_by(|a, b| a.1.total_cmp(&b.1));
            let Some((i, _)) = worst else { break };
            fixed[i] = Some(x[i].clamp(0.0, self.upper[i]));
            let free: Vec<usize> = (0..n).filter(|&j| fixed[j].is_none()).collect();
            let mut residual = DVector::from_column_slice(demand);
            for (j, value) in fixed.iter().enumerate() {
                if let Some(value) = value {
                    residual -= self.matrix.column(j) * *value;
                }
            }
            for (j, value) in fixed.iter().enumerate() {
                if let Some(value) = value {
                    x[j] = *value;
                }
            }
            if free.is_empty() {
                break;
            }
            let columns: Vec<_> = free
                .iter()
                .map(|&j| self.matrix.column(j).into_owned())
                .collect();
            let solution = pseudo_inverse(&DMatrix::from_columns(&columns)) * residual;
            for (k, &j) in free.iter().enumerate() {
                x[j] = solution[k];
            }
        }
        self.clamp(&mut x);
        (x, true)
    }

    /// Allocation that meets the demand when it can; when it cannot, keeps every axis but
    /// yaw exact (if possible) and keeps the largest part of the yaw demand that fits.
    pub fn allocate_prioritised(&self, demand: &[f64]) -> Allocation {
        let x = self.unbounded(demand);
        if self.inside(&x) {
            let mut x = x;
            self.clamp(&mut x);
            return Allocation {
                speeds_squared: x,
                saturated: false,
                primary_saturated: false,
                yaw_scale: 1.0,
            };
        }
        let Some(yaw) = self.index_of(WrenchAxis::Mz) else {
            let (x, _) = self.allocate_bounded(demand);
            return Allocation {
                speeds_squared: x,
                saturated: true,
                primary_saturated: true,
                yaw_scale: 1.0,
            };
        };
        let mut without_yaw = demand.to_vec();
        without_yaw[yaw] = 0.0;
        let base = self.unbounded(&without_yaw);
        if !self.inside(&base) {
            // Even without yaw the demand does not fit: keep the moments (and the pushers'
            // force) and give up thrust, as far as that helps; otherwise least squares.
            let x = self
                .with_thrust_adjusted(&without_yaw)
                .unwrap_or_else(|| self.allocate_bounded(&without_yaw).0);
            return Allocation {
                speeds_squared: x,
                saturated: true,
                primary_saturated: true,
                yaw_scale: 0.0,
            };
        }
        // W^2(s) = base + s * yaw_part is linear in the yaw scale s: the largest s in [0, 1]
        // that keeps every rotor inside its bounds, in closed form.
        let mut yaw_only = vec![0.0; demand.len()];
        yaw_only[yaw] = demand[yaw];
        let yaw_part = self.unbounded(&yaw_only);
        let mut scale: f64 = 1.0;
        for i in 0..base.len() {
            let (b, y, u) = (base[i], yaw_part[i], self.upper[i]);
            if y < 0.0 {
                scale = scale.min((b / -y).max(0.0));
            } else if y > 0.0 {
                scale = scale.min(((u - b) / y).max(0.0));
            }
        }
        let mut x: Vec<f64> = base
            .iter()
            .zip(&yaw_part)
            .map(|(b, y)| b + scale * y)
            .collect();
        self.clamp(&mut x);
        Allocation {
            speeds_squared: x,
            saturated: true,
            primary_saturated: false,
            yaw_scale: scale,
        }
    }
}

impl Allocator {
    /// `W^2(T) = W^2_rest + T W^2_thrust` is linear in the thrust `T`: the thrust closest to
    /// the demand for which every rotor stays inside its bounds, with the other axes exact.
    /// `None` when no thrust works (the moments alone do not fit) or there is no thrust axis.
    fn with_thrust_adjusted(&self, demand: &[f64]) -> Option<Vec<f64>> {
        let thrust = self.index_of(WrenchAxis::Fz)?;
        let mut rest = demand.to_vec();
        rest[thrust] = 0.0;
        let mut unit = vec![0.0; demand.len()];
        unit[thrust] = 1.0;
        let base = self.unbounded(&rest);
        let per_newton = self.unbounded(&unit);
        let (mut low, mut high) = (0.0_f64, f64::INFINITY);
        // A rotor that takes no part in the thrust (a pusher) has a per-newton share that is
        // zero up to the round-off of the pseudo-inverse; bounding the thrust by that noise
        // would give the thrust up entirely, so it counts as zero.
        let largest_share = per_newton.iter().fold(0.0_f64, |m, t| m.max(t.abs()));
        for i in 0..base.len() {
            let (b, t, u) = (base[i], per_newton[i], self.upper[i]);
            if t.abs() <= 1e-9 * largest_share {
                if b < -1e-12 * u || b > u * (1.0 + 1e-12) {
                    return None;
                }
                continue;
            }
            let (a, c) = ((-b) / t, (u - b) / t);
            let (lo, hi) = if t > 0.0 { (a, c) } else { (c, a) };
            low = low.max(lo);
            high = high.min(hi);
        }
        if low > high {
            return None;
        }
        let chosen = demand[thrust].clamp(low, high);
        let mut x: Vec<f64> = base
            .iter()
            .zip(&per_newton)
            .map(|(b, t)| b + chosen * t)
            .collect();
        self.clamp(&mut x);
        Some(x)
    }
}

/// Whether any rotor thrusts mainly along body x (a pusher).
pub fn has_pushers(airframe: &Airframe) -> bool {
    airframe.rotors.iter().any(|r| r.axis.x.abs() > 0.5)
}

/// Largest forward force the pushers can give together (N).
pub fn pusher_capacity_n(airframe: &Airframe) -> f64 {
    airframe
        .rotors
        .iter()
        .filter(|r| r.axis.x > 0.5)
        .map(|r| r.thrust_coefficient_n_s2 * r.max_speed_rad_s * r.max_speed_rad_s * r.axis.x)
        .sum()
}

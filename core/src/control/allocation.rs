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
use nalgebra::{DMatrix, DVector, DVectorView, DVectorViewMut};
use std::borrow::Cow;
use std::sync::OnceLock;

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

    /// [`Allocation::speeds`] in the buffer of `speeds_squared` (the same `sqrt` of each,
    /// without a second allocation).
    pub fn into_speeds(self) -> Vec<f64> {
        let mut speeds = self.speeds_squared;
        for w in &mut speeds {
            *w = w.max(0.0).sqrt();
        }
        speeds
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
    /// `pinv` of the columns of `matrix` left free by [`Allocator::allocate_bounded`], by set.
    free_inverses: FreeInverses,
}

/// The redistributed pseudo-inverse needs `pinv` of the columns of the (constant) matrix that
/// are still free; a saturating controller asks for the same few sets every control period,
/// and an SVD per set and period would dominate its cost (`docs/benchmarks.md` has the
/// current figures). Each set's `pinv` is computed once, by the same code that would compute
/// it afresh, so the results are the same bits. Slot `mask` holds the set whose
/// bit `j` is rotor `j`; built on first saturation, only for up to [`FreeInverses::MAX_ROTORS`]
/// rotors (2^12 slots), beyond that every set is computed afresh.
#[derive(Debug, Clone, Default)]
struct FreeInverses(OnceLock<Vec<OnceLock<DMatrix<f64>>>>);

impl FreeInverses {
    const MAX_ROTORS: usize = 12;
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
            free_inverses: FreeInverses::default(),
        })
    }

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

    /// Lowers the rotor speed limits (rad/s) to what the drives can reach now; limits above
    /// the airframe's `max_speed_rad_s` (and non-finite ones) leave the rated limit.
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

    /// The present squared rotor speed bounds `W_max,i^2` (rad^2/s^2) the allocation holds
    /// to: the rated ones lowered by [`Allocator::set_speed_limits`].
    pub fn upper_squared_speeds(&self) -> &[f64] {
        &self.upper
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
        let mut x = vec![0.0; self.rotor_count()];
        self.unbounded_into(demand, &mut x);
        x
    }

    /// [`Allocator::unbounded`] into `out` (one entry per rotor), without allocating: the
    /// same `gemv` that `&DMatrix * DVector` runs, so the same bits.
    fn unbounded_into(&self, demand: &[f64], out: &mut [f64]) {
        assert_eq!(
            demand.len(),
            self.axes.len(),
            "one demand per allocation axis"
        );
        multiply_into(&self.pseudo_inverse, demand, out);
    }

    fn inside(&self, x: &[f64]) -> bool {
        // A relative tolerance keeps round-off at the bound from counting as saturation.
        x.iter()
            .zip(&self.upper)
            .all(|(v, u)| *v >= -1e-12 * u && *v <= u * (1.0 + 1e-12))
    }

    fn clamp(&self, x: &mut [f64]) {
        for (v, u) in x.iter_mut().zip(&self.upper) {
            *v = super::bounded(*v, 0.0, *u);
        }
    }

    /// Redistributed pseudo-inverse: `B W^2 = u` inside the rotor bounds where possible,
    /// otherwise least squares over the rotors left free. Returns `(W^2, saturated)`.
    pub fn allocate_bounded(&self, demand: &[f64]) -> (Vec<f64>, bool) {
        let mut x = self.unbounded(demand);
        let saturated = self.redistribute(demand, &mut x);
        (x, saturated)
    }

    /// The redistribution of [`Allocator::allocate_bounded`] in place: `x` holds
    /// `pinv(B) demand` on entry and the bounded `W^2` on return; whether it saturated.
    /// Scratch lives on the stack (see [`Scratch`]); the arithmetic is the one the allocating
    /// version did (column times value subtracted, `pinv * residual` by `gemv`).
    fn redistribute(&self, demand: &[f64], x: &mut [f64]) -> bool {
        if self.inside(x) {
            self.clamp(x);
            return false;
        }
        let n = self.rotor_count();
        let k = demand.len();
        let mut fixed: Scratch<Option<f64>> = Scratch::new(n, None);
        let mut free: Scratch<usize> = Scratch::new(n, 0);
        let mut residual: Scratch<f64> = Scratch::new(k, 0.0);
        let mut solution: Scratch<f64> = Scratch::new(n, 0.0);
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
            fixed[i] = Some(super::bounded(x[i], 0.0, self.upper[i]));
            let mut n_free = 0;
            for j in 0..n {
                if fixed[j].is_none() {
                    free[n_free] = j;
                    n_free += 1;
                }
            }
            residual.copy_from_slice(demand);
            for (j, value) in fixed.iter().enumerate() {
                if let Some(value) = value {
                    for (r, entry) in residual.iter_mut().enumerate() {
                        *entry -= self.matrix[(r, j)] * *value;
                    }
                }
            }
            for (j, value) in fixed.iter().enumerate() {
                if let Some(value) = value {
                    x[j] = *value;
                }
            }
            if n_free == 0 {
                break;
            }
            let free = &free[..n_free];
            let solution = &mut solution[..n_free];
            multiply_into(&self.free_pseudo_inverse(free), &residual, solution);
            for (k, &j) in free.iter().enumerate() {
                x[j] = solution[k];
            }
        }
        self.clamp(x);
        true
    }

    /// `pinv` of the columns `free` (increasing rotor indices) of the matrix.
    fn free_pseudo_inverse(&self, free: &[usize]) -> Cow<'_, DMatrix<f64>> {
        let compute = || {
            let columns: Vec<_> = free
                .iter()
                .map(|&j| self.matrix.column(j).into_owned())
                .collect();
            pseudo_inverse(&DMatrix::from_columns(&columns))
        };
        let n = self.rotor_count();
        if n > FreeInverses::MAX_ROTORS {
            return Cow::Owned(compute());
        }
        let slots = self
            .free_inverses
            .0
            .get_or_init(|| (0..1usize << n).map(|_| OnceLock::new()).collect());
        let mask = free.iter().fold(0usize, |m, &j| m | 1 << j);
        Cow::Borrowed(slots[mask].get_or_init(compute))
    }

    /// Allocation that meets the demand when it can; when it cannot, keeps every axis but
    /// yaw exact (if possible) and keeps the largest part of the yaw demand that fits.
    /// The only allocation is the returned `W^2`; intermediate vectors live on the stack.
    pub fn allocate_prioritised(&self, demand: &[f64]) -> Allocation {
        let mut speeds_squared = vec![0.0; self.rotor_count()];
        let flags = self.allocate_prioritised_into(demand, &mut speeds_squared);
        Allocation {
            speeds_squared,
            saturated: flags.saturated,
            primary_saturated: flags.primary_saturated,
            yaw_scale: flags.yaw_scale,
        }
    }

    /// [`Allocator::allocate_prioritised`] into `x` (one entry per rotor: `W^2` on return),
    /// without allocating: the same arithmetic, so the same bits.
    pub(crate) fn allocate_prioritised_into(&self, demand: &[f64], x: &mut [f64]) -> Prioritised {
        let n = self.rotor_count();
        assert_eq!(x.len(), n, "one squared speed per rotor");
        self.unbounded_into(demand, x);
        if self.inside(x) {
            self.clamp(x);
            return Prioritised {
                saturated: false,
                primary_saturated: false,
                yaw_scale: 1.0,
            };
        }
        let Some(yaw) = self.index_of(WrenchAxis::Mz) else {
            // `x` is already `pinv(B) demand`, where the bounded allocation starts.
            self.redistribute(demand, x);
            return Prioritised {
                saturated: true,
                primary_saturated: true,
                yaw_scale: 1.0,
            };
        };
        let mut without_yaw: Scratch<f64> = Scratch::new(demand.len(), 0.0);
        without_yaw.copy_from_slice(demand);
        without_yaw[yaw] = 0.0;
        let mut base: Scratch<f64> = Scratch::new(n, 0.0);
        self.unbounded_into(&without_yaw, &mut base);
        if !self.inside(&base) {
            // Even without yaw the demand does not fit: keep the moments (and the pushers'
            // force) and give up thrust, as far as that helps; otherwise least squares.
            if !self.with_thrust_adjusted(&without_yaw, x) {
                x.copy_from_slice(&base);
                self.redistribute(&without_yaw, x);
            }
            return Prioritised {
                saturated: true,
                primary_saturated: true,
                yaw_scale: 0.0,
            };
        }
        // W^2(s) = base + s * yaw_part is linear in the yaw scale s: the largest s in [0, 1]
        // that keeps every rotor inside its bounds, in closed form.
        let mut yaw_only: Scratch<f64> = Scratch::new(demand.len(), 0.0);
        yaw_only[yaw] = demand[yaw];
        let mut yaw_part: Scratch<f64> = Scratch::new(n, 0.0);
        self.unbounded_into(&yaw_only, &mut yaw_part);
        // Yaw shares at the round-off of the pseudo-inverse do not bound the scale: a rotor
        // that yaw does not use (a pusher, whose axis gives no yaw moment) may sit at its lower
        // bound (idle while the vehicle brakes), where a share of -1e-20 would otherwise give
        // up the whole yaw demand.
        let mut scale: f64 = 1.0;
        for i in 0..base.len() {
            let (b, y, u) = (base[i], yaw_part[i], self.upper[i]);
            if y < -1e-9 * u {
                scale = scale.min((b / -y).max(0.0));
            } else if y > 1e-9 * u {
                scale = scale.min(((u - b) / y).max(0.0));
            }
        }
        for i in 0..n {
            x[i] = base[i] + scale * yaw_part[i];
        }
        self.clamp(x);
        Prioritised {
            saturated: true,
            primary_saturated: false,
            yaw_scale: scale,
        }
    }
}

/// [`Allocator::allocate_prioritised_into`] for demands that differ in one entry only (the
/// yaw torque the spin-up reaction's root search varies), faster and with the same bits. `pinv(B) u` is the `gemv`
/// of [`multiply_into`]: `y_i = a_i0 u_0`, then `y_i = a_ij u_j + y_i` column after column
/// (nalgebra's `alpha a_ij u_j + beta y_i` with `alpha = beta = 1`, whose products by 1 are
/// exact; IEEE addition commutes exactly, so `y_i += a_ij u_j` is the same). The columns before the varying one give the same partial sums for every value, so
/// they are summed once; each value then costs the remaining columns. When that solution is
/// inside the bounds it is the allocation (clamped, as `allocate_prioritised_into` does);
/// otherwise the full allocation runs on the demand with that value.
pub(crate) struct OneAxisSweep<'a> {
    allocator: &'a Allocator,
    axis: usize,
    demand: Scratch<f64>,
    /// The `gemv` partial sums over the columns before `axis` (unused when `axis` is 0).
    prefix: Scratch<f64>,
    /// The bounds of [`Allocator::inside`], `-1e-12 u` and `u (1 + 1e-12)` per rotor.
    inside_low: Scratch<f64>,
    inside_high: Scratch<f64>,
}

impl<'a> OneAxisSweep<'a> {
    pub(crate) fn new(allocator: &'a Allocator, demand: &[f64], axis: usize) -> Self {
        let n = allocator.rotor_count();
        assert_eq!(
            demand.len(),
            allocator.axes.len(),
            "one demand per allocation axis"
        );
        assert!(
            axis < demand.len(),
            "the varying axis is one of the demand's"
        );
        let mut copy: Scratch<f64> = Scratch::new(demand.len(), 0.0);
        copy.copy_from_slice(demand);
        let mut prefix: Scratch<f64> = Scratch::new(n, 0.0);
        let pinv = &allocator.pseudo_inverse;
        for j in 0..axis {
            for (i, y) in prefix.iter_mut().enumerate() {
                let term = pinv[(i, j)] * demand[j];
                *y = if j == 0 { term } else { term + *y };
            }
        }
        let mut inside_low: Scratch<f64> = Scratch::new(n, 0.0);
        let mut inside_high: Scratch<f64> = Scratch::new(n, 0.0);
        for ((low, high), u) in inside_low
            .iter_mut()
            .zip(inside_high.iter_mut())
            .zip(&allocator.upper)
        {
            *low = -1e-12 * u;
            *high = u * (1.0 + 1e-12);
        }
        OneAxisSweep {
            allocator,
            axis,
            demand: copy,
            prefix,
            inside_low,
            inside_high,
        }
    }

    /// The allocation of the demand with `value` on the varying axis, into `x`.
    pub(crate) fn allocate_into(&mut self, value: f64, x: &mut [f64]) -> Prioritised {
        let allocator = self.allocator;
        let (axis, k, n) = (self.axis, self.demand.len(), x.len());
        assert_eq!(n, allocator.rotor_count(), "one squared speed per rotor");
        // Column-major storage: column `j` of `pinv` is `data[j n..(j + 1) n]`.
        let data = allocator.pseudo_inverse.as_slice();
        let column = &data[axis * n..(axis + 1) * n];
        if axis == 0 {
            for (y, a) in x.iter_mut().zip(column) {
                *y = a * value;
            }
        } else {
            for ((y, a), partial) in x.iter_mut().zip(column).zip(self.prefix.iter()) {
                *y = a * value + partial;
            }
        }
        for j in axis + 1..k {
            let entry = self.demand[j];
            for (y, a) in x.iter_mut().zip(&data[j * n..(j + 1) * n]) {
                *y += a * entry;
            }
        }
        // [`Allocator::inside`] on the bounds formed once, every rotor tested (no early
        // exit, so the loop has no branch per rotor).
        let mut inside = true;
        for ((v, low), high) in x
            .iter()
            .zip(self.inside_low.iter())
            .zip(self.inside_high.iter())
        {
            inside &= *v >= *low && *v <= *high;
        }
        if inside {
            allocator.clamp(x);
            return Prioritised {
                saturated: false,
                primary_saturated: false,
                yaw_scale: 1.0,
            };
        }
        self.demand[axis] = value;
        allocator.allocate_prioritised_into(&self.demand, x)
    }
}

/// What [`Allocator::allocate_prioritised_into`] reports besides `W^2`: the flags and the
/// yaw scale of [`Allocation`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Prioritised {
    pub saturated: bool,
    pub primary_saturated: bool,
    pub yaw_scale: f64,
}

impl Allocator {
    /// `W^2(T) = W^2_rest + T W^2_thrust` is linear in the thrust `T`: the thrust closest to
    /// the demand for which every rotor stays inside its bounds, with the other axes exact,
    /// written to `out`. `false` (and `out` untouched) when no thrust works (the moments
    /// alone do not fit) or there is no thrust axis.
    fn with_thrust_adjusted(&self, demand: &[f64], out: &mut [f64]) -> bool {
        let Some(thrust) = self.index_of(WrenchAxis::Fz) else {
            return false;
        };
        let n = self.rotor_count();
        let mut rest: Scratch<f64> = Scratch::new(demand.len(), 0.0);
        rest.copy_from_slice(demand);
        rest[thrust] = 0.0;
        let mut unit: Scratch<f64> = Scratch::new(demand.len(), 0.0);
        unit[thrust] = 1.0;
        let mut base: Scratch<f64> = Scratch::new(n, 0.0);
        let mut per_newton: Scratch<f64> = Scratch::new(n, 0.0);
        self.unbounded_into(&rest, &mut base);
        self.unbounded_into(&unit, &mut per_newton);
        let (mut low, mut high) = (0.0_f64, f64::INFINITY);
        // A rotor that takes no part in the thrust (a pusher) has a per-newton share that is
        // zero up to the round-off of the pseudo-inverse; bounding the thrust by that noise
        // would give the thrust up entirely, so it counts as zero.
        let largest_share = per_newton.iter().fold(0.0_f64, |m, t| m.max(t.abs()));
        for i in 0..n {
            let (b, t, u) = (base[i], per_newton[i], self.upper[i]);
            if t.abs() <= 1e-9 * largest_share {
                if b < -1e-12 * u || b > u * (1.0 + 1e-12) {
                    return false;
                }
                continue;
            }
            let (a, c) = ((-b) / t, (u - b) / t);
            let (lo, hi) = if t > 0.0 { (a, c) } else { (c, a) };
            low = low.max(lo);
            high = high.min(hi);
        }
        if low > high {
            return false;
        }
        let chosen = super::bounded(demand[thrust], low, high);
        for i in 0..n {
            out[i] = base[i] + chosen * per_newton[i];
        }
        self.clamp(out);
        true
    }
}

/// `out = matrix * v` by the `gemv` that `&DMatrix * DVector` runs (same bits, no allocation).
fn multiply_into(matrix: &DMatrix<f64>, v: &[f64], out: &mut [f64]) {
    let rows = out.len();
    let mut y = DVectorViewMut::from_slice(out, rows);
    y.gemv(1.0, matrix, &DVectorView::from_slice(v, v.len()), 0.0);
}

/// A scratch slice of `len` values: on the stack up to [`Scratch::STACK`] entries (every
/// shipped vehicle has 4 or 6 rotors and at most 6 demand axes), on the heap beyond.
pub(crate) struct Scratch<T: Copy> {
    stack: [T; Scratch::<f64>::STACK],
    heap: Vec<T>,
    len: usize,
}

impl Scratch<f64> {
    const STACK: usize = 16;
}

impl<T: Copy> Scratch<T> {
    pub(crate) fn new(len: usize, fill: T) -> Self {
        Scratch {
            stack: [fill; Scratch::<f64>::STACK],
            heap: if len > Scratch::<f64>::STACK {
                vec![fill; len]
            } else {
                Vec::new()
            },
            len,
        }
    }
}

impl<T: Copy> std::ops::Deref for Scratch<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        if self.len > Scratch::<f64>::STACK {
            &self.heap
        } else {
            &self.stack[..self.len]
        }
    }
}

impl<T: Copy> std::ops::DerefMut for Scratch<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        if self.len > Scratch::<f64>::STACK {
            &mut self.heap
        } else {
            &mut self.stack[..self.len]
        }
    }
}

/// Whether a rotor thrusts mainly along body x (a pusher).
pub fn is_pusher(rotor: &crate::airframe::Rotor) -> bool {
    rotor.axis.x.abs() > 0.5
}

/// Whether any rotor is a pusher ([`is_pusher`]).
pub fn has_pushers(airframe: &Airframe) -> bool {
    airframe.rotors.iter().any(is_pusher)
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

/// A demand drawn for the allocation's tests: the weight `weight_n` plus a thrust change,
/// a tenth of the weight along x and torques of `torque_n_m`, each by `spread` times a draw
/// (`draw(j)` for axis `j`); spreads of several times hover saturate on every side.
#[cfg(test)]
pub(crate) fn drawn_demand(
    allocator: &Allocator,
    weight_n: f64,
    torque_n_m: f64,
    spread: f64,
    draw: impl Fn(u64) -> f64,
) -> Vec<f64> {
    allocator
        .axes()
        .iter()
        .enumerate()
        .map(|(j, axis)| match axis {
            WrenchAxis::Fz => weight_n * (1.0 + 0.3 * spread * draw(j as u64)),
            WrenchAxis::Fx => 0.1 * weight_n * spread * draw(j as u64),
            _ => torque_n_m * spread * draw(j as u64),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sweep's allocations are [`Allocator::allocate_prioritised`]'s bit for bit (the
    /// controllers' commands, and so every flight, must not move): for every vehicle, every
    /// axis as the varying one, and demands from hover to far beyond the rotors' bounds
    /// (so that both the fast path and the full allocation answer). The partial sums reuse
    /// `gemv`'s order; an order that rounds differently shows in the last bits, which a
    /// comparison of the same products summed from the last column first confirms here.
    #[test]
    fn one_axis_sweep_allocates_as_allocate_prioritised_bit_for_bit() {
        let mut compared = (0, 0);
        let mut order_shows = false;
        for name in ["thesis-quad", "six-motor", "crazyflie21-brushed"] {
            let vehicle = crate::Preset::shipped(name).unwrap().build().unwrap();
            let allocator = Allocator::new(
                &vehicle.airframe,
                &Allocator::vehicle_axes(&vehicle.airframe),
            )
            .unwrap();
            let n = allocator.rotor_count();
            let k = allocator.axes().len();
            let weight_n = vehicle.airframe.mass_kg * 9.81;
            let arm = 0.05 * weight_n;
            for trial in 0..200u64 {
                let draw = |i: u64| crate::random::standard_normal(3, trial, i);
                // Scale 0.2 .. 5 times hover: well inside, and saturated on every side.
                let spread = 0.2 * 25f64.powf(crate::random::uniform(4, trial, 0));
                let demand = drawn_demand(&allocator, weight_n, arm, spread, draw);
                for axis in 0..k {
                    let mut sweep = OneAxisSweep::new(&allocator, &demand, axis);
                    let mut x = vec![f64::NAN; n];
                    for m in 0..4u64 {
                        let value = demand[axis] * (1.0 + 0.5 * draw(10 + m));
                        let flags = sweep.allocate_into(value, &mut x);
                        let mut changed = demand.clone();
                        changed[axis] = value;
                        let expected = allocator.allocate_prioritised(&changed);
                        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                        assert_eq!(bits(&x), bits(&expected.speeds_squared), "{name} {trial}");
                        assert_eq!(flags.saturated, expected.saturated);
                        assert_eq!(flags.primary_saturated, expected.primary_saturated);
                        assert_eq!(flags.yaw_scale.to_bits(), expected.yaw_scale.to_bits());
                        if expected.saturated {
                            compared.1 += 1;
                        } else {
                            compared.0 += 1;
                        }
                        let unbounded = allocator.unbounded(&changed);
                        for (i, y) in unbounded.iter().enumerate() {
                            let reversed = (0..k).rev().fold(0.0, |s, j| {
                                allocator.pseudo_inverse[(i, j)] * changed[j] + s
                            });
                            order_shows |= reversed.to_bits() != y.to_bits();
                        }
                    }
                }
            }
        }
        assert!(compared.0 > 500 && compared.1 > 500, "{compared:?}");
        assert!(order_shows);
    }
}

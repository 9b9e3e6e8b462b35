//! Dormand–Prince 5(4) with adaptive steps and its dense output (the
//! coefficients and the step control in [`dp`]: Dormand & Prince 1980;
//! Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.4–II.6, their DOPRI5).

use super::adaptive::{Adaptive, StepControl};
use super::{Exact, Restart, State, Stepper};
use crate::exec::tableau::dp;
use crate::exec::{Rhs, RunError};

/// Dormand–Prince 5(4).
#[derive(Debug)]
pub struct DormandPrince {
    /// Tolerances and step size.
    adapt: Adaptive,
    /// Stages 2–6 (`k[0..5]`).
    k: [Vec<f64>; 6],
    /// A stage's point and its rates.
    stage: State,
    /// The step's end (the FSAL stage 7 is `end.f`).
    end: State,
    /// The dense output's coefficients `r2..r5` of the last step (`CONTD5`;
    /// `n` each), and whether they are the last step's.
    cont: [Vec<f64>; 4],
    dense: bool,
    /// The oscillators integrated exactly (`run.exact_linear`), if any.
    exact: Option<Exact>,
}

impl DormandPrince {
    /// Dormand–Prince with tolerances `rtol`, `atol` and largest step
    /// `max_step` on `n` states.
    pub fn new(rtol: f64, atol: f64, max_step: f64, n: usize) -> Self {
        let v = || vec![0.0; n];
        let control = StepControl {
            safety: dp::SAFETY,
            fac_min: dp::FAC_MIN,
            fac_max: dp::FAC_MAX,
            exponent: 0.2,
            beta: 0.0,
            beta_share: 0.75,
        };
        DormandPrince {
            adapt: Adaptive::new(rtol, atol, max_step, control),
            k: [v(), v(), v(), v(), v(), v()],
            stage: State::new(n),
            end: State::new(n),
            cont: [v(), v(), v(), v()],
            dense: false,
            exact: None,
        }
    }

    /// The same, with `exact`'s oscillators set from their solution at
    /// every stage point, at the step's end and in the dense output, and
    /// left out of the error norm.
    pub fn with_exact(mut self, exact: Option<Exact>) -> Self {
        self.exact = exact;
        self
    }

    /// The same, with the step control's `beta` (a PI controller if > 0).
    pub fn with_beta(mut self, beta: f64) -> Self {
        self.adapt.set_beta(beta);
        self
    }
}

impl Stepper for DormandPrince {
    fn lands_on_samples(&self) -> bool {
        false
    }

    fn choose(
        &mut self,
        rhs: &mut Rhs,
        cur: &mut State,
        target: f64,
    ) -> Result<(f64, f64), RunError> {
        self.adapt
            .choose(rhs, cur, target, &mut self.end, &mut self.stage.x)
    }

    fn try_step(&mut self, rhs: &mut Rhs, cur: &State, h: f64) -> Result<bool, RunError> {
        let n = cur.x.len();
        self.dense = false;
        let rows: [&[f64]; 5] = [
            &dp::A[1][..1],
            &dp::A[2][..2],
            &dp::A[3][..3],
            &dp::A[4][..4],
            &dp::A[5][..5],
        ];
        for (s, row) in rows.iter().enumerate() {
            stage_point(&mut self.stage.x, &cur.x, &cur.f, &self.k, row, h);
            if let Some(e) = &self.exact {
                e.set(rhs.operate, dp::C[s + 1] * h, &cur.x, &mut self.stage.x);
            }
            rhs.eval_rates(rhs.t + dp::C[s + 1] * h, &self.stage.x, &mut self.stage.f)?;
            std::mem::swap(&mut self.k[s], &mut self.stage.f);
        }
        // k[0..5] are stages 2..6; every vector sliced to n so that
        // the loops index without bounds checks
        let b = dp::A[6];
        let (x, f) = (&cur.x[..n], &cur.f[..n]);
        let (k1, k2, k3, k4) = (
            &self.k[1][..n],
            &self.k[2][..n],
            &self.k[3][..n],
            &self.k[4][..n],
        );
        let xn = &mut self.end.x[..n];
        for i in 0..n {
            xn[i] = x[i]
                + h * (b[0] * f[i] + b[2] * k1[i] + b[3] * k2[i] + b[4] * k3[i] + b[5] * k4[i]);
        }
        if let Some(e) = &self.exact {
            e.set(rhs.operate, h, &cur.x, &mut self.end.x);
        }
        rhs.eval(rhs.t + h, &self.end.x, &mut self.end.f)?;
        let e = dp::E;
        // an exact oscillator's states count for nothing (0), the others
        // as they are (1: the product is exact, the sum unchanged)
        let mask = self.exact.as_ref().map(|e| &e.mask[..n]);
        let (xn, fnew) = (&self.end.x[..n], &self.end.f[..n]);
        let mut err2 = 0.0;
        for i in 0..n {
            let est = h
                * (e[0] * f[i]
                    + e[2] * k1[i]
                    + e[3] * k2[i]
                    + e[4] * k3[i]
                    + e[5] * k4[i]
                    + e[6] * fnew[i]);
            let est = match mask {
                Some(m) => est * m[i],
                None => est,
            };
            let sk = self.adapt.weight(i, x[i], xn[i]);
            err2 += (est / sk).powi(2);
        }
        let err = if n == 0 {
            0.0
        } else {
            (err2 / n as f64).sqrt()
        };
        self.adapt.judge(rhs, h, err)
    }

    fn accept(&mut self, cur: &mut State) {
        std::mem::swap(cur, &mut self.end);
    }

    /// The dense output of order 4 (Hairer, Nørsett & Wanner §II.6, their
    /// `CONTD5`), from the step's stages: no evaluation. Its coefficients
    /// once a step (a step's crest probes, samples and event search ask
    /// for several points), then the polynomial in `theta`.
    fn interpolate(
        &mut self,
        rhs: &mut Rhs,
        cur: &State,
        theta: f64,
        h: f64,
        out: &mut [f64],
    ) -> Result<(), RunError> {
        let n = cur.x.len();
        if !self.dense {
            let d = dp::D;
            let [c2, c3, c4, c5] = &mut self.cont;
            let (c2, c3, c4, c5) = (&mut c2[..n], &mut c3[..n], &mut c4[..n], &mut c5[..n]);
            let (x, f, xn, fnew) = (&cur.x[..n], &cur.f[..n], &self.end.x[..n], &self.end.f[..n]);
            let (k1, k2, k3, k4) = (
                &self.k[1][..n],
                &self.k[2][..n],
                &self.k[3][..n],
                &self.k[4][..n],
            );
            for i in 0..n {
                let r2 = xn[i] - x[i];
                let r3 = h * f[i] - r2;
                c2[i] = r2;
                c3[i] = r3;
                c4[i] = r2 - h * fnew[i] - r3;
                c5[i] = h
                    * (d[0] * f[i]
                        + d[2] * k1[i]
                        + d[3] * k2[i]
                        + d[4] * k3[i]
                        + d[5] * k4[i]
                        + d[6] * fnew[i]);
            }
            self.dense = true;
        }
        let s1 = 1.0 - theta;
        let [r2, r3, r4, r5] = &self.cont;
        let (r2, r3, r4, r5) = (&r2[..n], &r3[..n], &r4[..n], &r5[..n]);
        for (i, out) in out[..n].iter_mut().enumerate() {
            *out = cur.x[i] + theta * (r2[i] + s1 * (r3[i] + theta * (r4[i] + s1 * r5[i])));
        }
        if let Some(e) = &self.exact {
            e.set(rhs.operate, theta * h, &cur.x, out);
        }
        Ok(())
    }

    fn restart(&mut self, why: Restart) {
        self.adapt.restart(why);
    }

    fn exact(&self) -> Option<&Exact> {
        self.exact.as_ref()
    }
}

/// A stage's point `xi = x + h·(row[0]·f + Σⱼ row[j]·k[j−1])`, summed left
/// to right (the order fixes the rounding). One loop per row length, over
/// slices of one length, so that nothing is bounds-checked.
fn stage_point(xi: &mut [f64], x: &[f64], f: &[f64], k: &[Vec<f64>; 6], row: &[f64], h: f64) {
    let n = xi.len();
    let (x, f) = (&x[..n], &f[..n]);
    match *row {
        [a0] => {
            for i in 0..n {
                xi[i] = x[i] + h * (a0 * f[i]);
            }
        }
        [a0, a1] => {
            let k0 = &k[0][..n];
            for i in 0..n {
                xi[i] = x[i] + h * (a0 * f[i] + a1 * k0[i]);
            }
        }
        [a0, a1, a2] => {
            let (k0, k1) = (&k[0][..n], &k[1][..n]);
            for i in 0..n {
                xi[i] = x[i] + h * (a0 * f[i] + a1 * k0[i] + a2 * k1[i]);
            }
        }
        [a0, a1, a2, a3] => {
            let (k0, k1, k2) = (&k[0][..n], &k[1][..n], &k[2][..n]);
            for i in 0..n {
                xi[i] = x[i] + h * (a0 * f[i] + a1 * k0[i] + a2 * k1[i] + a3 * k2[i]);
            }
        }
        [a0, a1, a2, a3, a4] => {
            let (k0, k1, k2, k3) = (&k[0][..n], &k[1][..n], &k[2][..n], &k[3][..n]);
            for i in 0..n {
                xi[i] = x[i] + h * (a0 * f[i] + a1 * k0[i] + a2 * k1[i] + a3 * k2[i] + a4 * k3[i]);
            }
        }
        _ => {
            for i in 0..n {
                let mut acc = row[0] * f[i];
                for (j, a) in row.iter().enumerate().skip(1) {
                    acc += a * k[j - 1][i];
                }
                xi[i] = x[i] + h * acc;
            }
        }
    }
}

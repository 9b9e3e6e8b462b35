//! Dormand–Prince 8(5,3) with adaptive steps and its dense output of order
//! 7 (Prince & Dormand 1981, "High order embedded Runge–Kutta formulae",
//! J. Comp. Appl. Math. 7; the coefficients, the error estimate and the
//! continuous extension as in Hairer, Nørsett & Wanner, *Solving ODEs I*,
//! 2nd ed., §II.5 and §II.6, and their code `dop853.f`).
//!
//! Twelve evaluations a step (the thirteenth stage is the next step's
//! first); the three further stages of the extension are evaluated only
//! in a step whose interior is asked for (a sample or an event inside it).

use super::adaptive::{Adaptive, StepControl};
use super::lanes::{Lanes, Pair};
use super::{Restart, State, Stepper};
use crate::exec::{Rhs, RunError};

/// The method's coefficients (`dop853.f`): 12 stages, the 13th (at the
/// step's end, FSAL) and 3 more for the extension. Written with the 30
/// digits `dop853.f` gives (the compiler rounds them to the nearest double).
#[allow(clippy::excessive_precision)]
pub mod tab {
    /// Nodes `c1..c16` (c13 = 1 is the step's end).
    pub const C: [f64; 16] = [
        0.0,
        0.526001519587677318785587544488e-1,
        0.789002279381515978178381316732e-1,
        0.118350341907227396726757197510,
        0.281649658092772603273242802490,
        0.333333333333333333333333333333,
        0.25,
        0.307692307692307692307692307692,
        0.651282051282051282051282051282,
        0.6,
        0.857142857142857142857142857142,
        1.0,
        1.0,
        0.1,
        0.2,
        0.777777777777777777777777777778,
    ];

    /// The nonzero entries `(j, a_ij)` of row `i` of `A` (row 12: the
    /// 8th-order weights `b`).
    pub const A: [&[(usize, f64)]; 16] = [
        &[],
        &[(0, 5.26001519587677318785587544488e-2)],
        &[
            (0, 1.97250569845378994544595329183e-2),
            (1, 5.91751709536136983633785987549e-2),
        ],
        &[
            (0, 2.95875854768068491816892993775e-2),
            (2, 8.87627564304205475450678981324e-2),
        ],
        &[
            (0, 2.41365134159266685502369798665e-1),
            (2, -8.84549479328286085344864962717e-1),
            (3, 9.24834003261792003115737966543e-1),
        ],
        &[
            (0, 3.7037037037037037037037037037e-2),
            (3, 1.70828608729473871279604482173e-1),
            (4, 1.25467687566822425016691814123e-1),
        ],
        &[
            (0, 3.7109375e-2),
            (3, 1.70252211019544039314978060272e-1),
            (4, 6.02165389804559606850219397283e-2),
            (5, -1.7578125e-2),
        ],
        &[
            (0, 3.70920001185047927108779319836e-2),
            (3, 1.70383925712239993810214054705e-1),
            (4, 1.07262030446373284651809199168e-1),
            (5, -1.53194377486244017527936158236e-2),
            (6, 8.27378916381402288758473766002e-3),
        ],
        &[
            (0, 6.24110958716075717114429577812e-1),
            (3, -3.36089262944694129406857109825),
            (4, -8.68219346841726006818189891453e-1),
            (5, 2.75920996994467083049415600797e1),
            (6, 2.01540675504778934086186788979e1),
            (7, -4.34898841810699588477366255144e1),
        ],
        &[
            (0, 4.77662536438264365890433908527e-1),
            (3, -2.48811461997166764192642586468),
            (4, -5.90290826836842996371446475743e-1),
            (5, 2.12300514481811942347288949897e1),
            (6, 1.52792336328824235832596922938e1),
            (7, -3.32882109689848629194453265587e1),
            (8, -2.03312017085086261358222928593e-2),
        ],
        &[
            (0, -9.3714243008598732571704021658e-1),
            (3, 5.18637242884406370830023853209),
            (4, 1.09143734899672957818500254654),
            (5, -8.14978701074692612513997267357),
            (6, -1.85200656599969598641566180701e1),
            (7, 2.27394870993505042818970056734e1),
            (8, 2.49360555267965238987089396762),
            (9, -3.0467644718982195003823669022),
        ],
        &[
            (0, 2.27331014751653820792359768449),
            (3, -1.05344954667372501984066689879e1),
            (4, -2.00087205822486249909675718444),
            (5, -1.79589318631187989172765950534e1),
            (6, 2.79488845294199600508499808837e1),
            (7, -2.85899827713502369474065508674),
            (8, -8.87285693353062954433549289258),
            (9, 1.23605671757943030647266201528e1),
            (10, 6.43392746015763530355970484046e-1),
        ],
        &[
            (0, 5.42937341165687622380535766363e-2),
            (5, 4.45031289275240888144113950566),
            (6, 1.89151789931450038304281599044),
            (7, -5.8012039600105847814672114227),
            (8, 3.1116436695781989440891606237e-1),
            (9, -1.52160949662516078556178806805e-1),
            (10, 2.01365400804030348374776537501e-1),
            (11, 4.47106157277725905176885569043e-2),
        ],
        &[
            (0, 5.61675022830479523392909219681e-2),
            (6, 2.53500210216624811088794765333e-1),
            (7, -2.46239037470802489917441475441e-1),
            (8, -1.24191423263816360469010140626e-1),
            (9, 1.5329179827876569731206322685e-1),
            (10, 8.20105229563468988491666602057e-3),
            (11, 7.56789766054569976138603589584e-3),
            (12, -8.298e-3),
        ],
        &[
            (0, 3.18346481635021405060768473261e-2),
            (5, 2.83009096723667755288322961402e-2),
            (6, 5.35419883074385676223797384372e-2),
            (7, -5.49237485713909884646569340306e-2),
            (10, -1.08347328697249322858509316994e-4),
            (11, 3.82571090835658412954920192323e-4),
            (12, -3.40465008687404560802977114492e-4),
            (13, 1.41312443674632500278074618366e-1),
        ],
        &[
            (0, -4.28896301583791923408573538692e-1),
            (5, -4.69762141536116384314449447206),
            (6, 7.68342119606259904184240953878),
            (7, 4.06898981839711007970213554331),
            (8, 3.56727187455281109270669543021e-1),
            (12, -1.39902416515901462129418009734e-3),
            (13, 2.9475147891527723389556272149),
            (14, -9.15095847217987001081870187138),
        ],
    ];

    /// The 5th-order error estimate: `err5 = h·Σ E5_j k_j`.
    pub const E5: &[(usize, f64)] = &[
        (0, 0.1312004499419488073250102996e-1),
        (5, -0.1225156446376204440720569753e1),
        (6, -0.4957589496572501915214079952),
        (7, 0.1664377182454986536961530415e1),
        (8, -0.3503288487499736816886487290),
        (9, 0.3341791187130174790297318841),
        (10, 0.8192320648511571246570742613e-1),
        (11, -0.2235530786388629525884427845e-1),
    ];

    /// The 3rd-order estimate: `err3 = h·Σ (b_j − bhh_j) k_j`, `bhh` nonzero at
    /// stages 1, 9 and 12.
    pub const BHH: [(usize, f64); 3] = [
        (0, 0.244094488188976377952755905512),
        (8, 0.733846688281611857341361741547),
        (11, 0.220588235294117647058823529412e-1),
    ];

    /// The extension's coefficients `d4..d7` over the 16 stages.
    pub const D: [&[(usize, f64)]; 4] = [
        &[
            (0, -0.84289382761090128651353491142e1),
            (5, 0.56671495351937776962531783590),
            (6, -0.30689499459498916912797304727e1),
            (7, 0.23846676565120698287728149680e1),
            (8, 0.21170345824450282767155149946e1),
            (9, -0.87139158377797299206789907490),
            (10, 0.22404374302607882758541771650e1),
            (11, 0.63157877876946881815570249290),
            (12, -0.88990336451333310820698117400e-1),
            (13, 0.18148505520854727256656404962e2),
            (14, -0.91946323924783554000451984436e1),
            (15, -0.44360363875948939664310572000e1),
        ],
        &[
            (0, 0.10427508642579134603413151009e2),
            (5, 0.24228349177525818288430175319e3),
            (6, 0.16520045171727028198505394887e3),
            (7, -0.37454675472269020279518312152e3),
            (8, -0.22113666853125306036270938578e2),
            (9, 0.77334326684722638389603898808e1),
            (10, -0.30674084731089398182061213626e2),
            (11, -0.93321305264302278729567221706e1),
            (12, 0.15697238121770843886131091075e2),
            (13, -0.31139403219565177677282850411e2),
            (14, -0.93529243588444783865713862664e1),
            (15, 0.35816841486394083752465898540e2),
        ],
        &[
            (0, 0.19985053242002433820987653617e2),
            (5, -0.38703730874935176555105901742e3),
            (6, -0.18917813819516756882830838328e3),
            (7, 0.52780815920542364900561016686e3),
            (8, -0.11573902539959630126141871134e2),
            (9, 0.68812326946963000169666922661e1),
            (10, -0.10006050966910838403183860980e1),
            (11, 0.77771377980534432092869265740),
            (12, -0.27782057523535084065932004339e1),
            (13, -0.60196695231264120758267380846e2),
            (14, 0.84320405506677161018159903784e2),
            (15, 0.11992291136182789328035130030e2),
        ],
        &[
            (0, -0.25693933462703749003312586129e2),
            (5, -0.15418974869023643374053993627e3),
            (6, -0.23152937917604549567536039109e3),
            (7, 0.35763911791061412378285349910e3),
            (8, 0.93405324183624310003907691704e2),
            (9, -0.37458323136451633156875139351e2),
            (10, 0.10409964950896230045147246184e3),
            (11, 0.29840293426660503123344363579e2),
            (12, -0.43533456590011143754432175058e2),
            (13, 0.96324553959188282948394950600e2),
            (14, -0.39177261675615439165231486172e2),
            (15, -0.14972683625798562581422125276e3),
        ],
    ];

    /// Step control (`dop853.f`'s defaults): the safety factor,
    pub const SAFETY: f64 = 0.9;
    /// the step's largest shrink,
    pub const FAC_MIN: f64 = 1.0 / 3.0;
    /// its largest growth,
    pub const FAC_MAX: f64 = 6.0;
    /// and the exponent of the error, 1/8.
    pub const EXPONENT: f64 = 1.0 / 8.0;
}

/// Dormand–Prince 8(5,3).
///
/// The states are taken two at a time (a block: [`Lanes`], one SSE2
/// register), and each block keeps its 16 stages' rates together
/// (`k[b][s]`), so that every sum `Σ_j a_j k_j` of a row is, block by
/// block, a load at a fixed offset, a multiplication and an addition per
/// term, its coefficients constants: each row is summed by its own
/// instance of [`sum`] (the row a constant, its terms unrolled). Each
/// lane's sum is the one taken state by state (from `0.0`, the row's terms
/// in order), so the bits are those of the plain loops. A last block's
/// second lane, past the states, stays zero. A vector of blocks is the
/// states in order (`as_flattened`), so the evaluation reads and writes
/// them in place.
#[derive(Debug)]
pub struct Dop853 {
    /// Tolerances and step size.
    adapt: Adaptive,
    /// The 16 stages' rates, block by block: stage 0 the step's start, 12
    /// its end.
    k: Vec<[Pair; 16]>,
    /// The step's start, by block.
    x: Vec<Pair>,
    /// The step's end, by block.
    y: Vec<Pair>,
    /// Whether stages 13..16 and the extension's coefficients are those of
    /// the last step.
    extended: bool,
    /// A stage's point (the evaluation reads the first `n` values).
    point: Vec<Pair>,
    /// A stage's rates (the evaluation writes the first `n`, the rest stay
    /// zero).
    rates: Vec<Pair>,
    /// The step's error sums by block: the 3rd-order `Σ (b_j − bhh_j)
    /// k_j` and the 5th-order `Σ E5_j k_j`.
    err: Vec<[Pair; 2]>,
    /// The extension's coefficients of the last step by block: `dy`, `r1`,
    /// `r2` and `d4..d7` (`dop853.f`'s `rcont1..8` but the first).
    cont: Vec<[Pair; 7]>,
    /// The step's end (its rates are stage 12's too).
    end: State,
}

/// The blocks `rates` into stage `s` of the blocks `k`.
#[inline(always)]
fn put(k: &mut [[Pair; 16]], s: usize, rates: &[Pair]) {
    for (kb, r) in k.iter_mut().zip(rates) {
        kb[s] = *r;
    }
}

/// The values `f`, one per state, into stage `s` of the blocks `k` (a
/// last block's second lane, past the states, stays as it is: zero).
#[inline(always)]
fn put_values(k: &mut [[Pair; 16]], s: usize, f: &[f64]) {
    let pairs = f.chunks_exact(2);
    let last = pairs.remainder();
    for (kb, p) in k.iter_mut().zip(pairs) {
        kb[s] = [p[0], p[1]];
    }
    if let (Some(kb), [v]) = (k.get_mut(f.len() / 2), last) {
        kb[s][0] = *v;
    }
}

/// `Σ_j a_j k_j` over the terms `(j, a_j)` of `row` for one block of
/// stages `k`, each lane from `0.0`, the terms in the row's order (state by
/// state the same operations as `acc = 0.0; acc += a_j·k_j`, so the same
/// bits). Inlined into a caller whose `row` is a constant, the terms
/// unroll.
#[inline(always)]
fn sum(row: &[(usize, f64)], k: &[Pair; 16]) -> Lanes {
    let mut acc = Lanes::zero();
    for &(j, a) in row {
        acc = acc.add(Lanes::splat(a).mul(Lanes::load(&k[j])));
    }
    acc
}

impl Dop853 {
    /// Dormand–Prince 8(5,3) with tolerances `rtol`, `atol` and largest
    /// step `max_step` on `n` states.
    pub fn new(rtol: f64, atol: f64, max_step: f64, n: usize) -> Self {
        let control = StepControl {
            safety: tab::SAFETY,
            fac_min: tab::FAC_MIN,
            fac_max: tab::FAC_MAX,
            exponent: tab::EXPONENT,
            beta: 0.0,
            beta_share: 0.2,
        };
        let blocks = n.div_ceil(2);
        Dop853 {
            adapt: Adaptive::new(rtol, atol, max_step, control),
            k: vec![[[0.0; 2]; 16]; blocks],
            x: vec![[0.0; 2]; blocks],
            y: vec![[0.0; 2]; blocks],
            extended: false,
            point: vec![[0.0; 2]; blocks],
            rates: vec![[0.0; 2]; blocks],
            err: vec![[[0.0; 2]; 2]; blocks],
            cont: vec![[[0.0; 2]; 7]; blocks],
            end: State::new(n),
        }
    }

    /// The same, with the step control's `beta` (a PI controller if > 0).
    pub fn with_beta(mut self, beta: f64) -> Self {
        self.adapt.set_beta(beta);
        self
    }

    /// Evaluate stage `S` of a step of `h` from `self.x` at `rhs.t` into
    /// its rates (inlined into the step: 1.4 M instructions fewer in the
    /// bundled run of 328 M, its time the same within the noise).
    #[inline(always)]
    fn stage<const S: usize>(&mut self, rhs: &mut Rhs, h: f64) -> Result<(), RunError> {
        let n = self.end.x.len();
        let hv = Lanes::splat(h);
        for ((p, kb), xb) in self.point.iter_mut().zip(&self.k).zip(&self.x) {
            Lanes::load(xb).add(hv.mul(sum(tab::A[S], kb))).store(p);
        }
        rhs.eval_rates(
            rhs.t + tab::C[S] * h,
            &self.point.as_flattened()[..n],
            &mut self.rates.as_flattened_mut()[..n],
        )?;
        put(&mut self.k, S, &self.rates);
        Ok(())
    }

    /// The extension's coefficient `d(4 + M)` of a step of `h` (its row a
    /// constant, as a stage's).
    fn cont_row<const M: usize>(&mut self, h: f64) {
        let hv = Lanes::splat(h);
        for (c, kb) in self.cont.iter_mut().zip(&self.k) {
            hv.mul(sum(tab::D[M], kb)).store(&mut c[3 + M]);
        }
    }
}

impl Stepper for Dop853 {
    fn lands_on_samples(&self) -> bool {
        false
    }

    fn choose(
        &mut self,
        rhs: &mut Rhs,
        cur: &mut State,
        target: f64,
    ) -> Result<(f64, f64), RunError> {
        let scratch = self.point.as_flattened_mut();
        self.adapt.choose(rhs, cur, target, &mut self.end, scratch)
    }

    fn try_step(&mut self, rhs: &mut Rhs, cur: &State, h: f64) -> Result<bool, RunError> {
        let n = cur.x.len();
        self.extended = false;
        self.x.as_flattened_mut()[..n].copy_from_slice(&cur.x);
        put_values(&mut self.k, 0, &cur.f);
        self.stage::<1>(rhs, h)?;
        self.stage::<2>(rhs, h)?;
        self.stage::<3>(rhs, h)?;
        self.stage::<4>(rhs, h)?;
        self.stage::<5>(rhs, h)?;
        self.stage::<6>(rhs, h)?;
        self.stage::<7>(rhs, h)?;
        self.stage::<8>(rhs, h)?;
        self.stage::<9>(rhs, h)?;
        self.stage::<10>(rhs, h)?;
        self.stage::<11>(rhs, h)?;
        // the step's end from the 8th-order sum, and the 3rd-order error
        // from it: `Σ b_j k_j − Σ bhh_j k_j`, term by term
        let hv = Lanes::splat(h);
        let blocks = self
            .err
            .iter_mut()
            .zip(&mut self.y)
            .zip(&self.k)
            .zip(&self.x);
        for (((e, y), kb), xb) in blocks {
            let b = sum(tab::A[12], kb);
            let mut a3 = b;
            for &(j, c) in &tab::BHH {
                a3 = a3.sub(Lanes::splat(c).mul(Lanes::load(&kb[j])));
            }
            a3.store(&mut e[0]);
            Lanes::load(xb).add(hv.mul(b)).store(y);
        }
        self.end.x.copy_from_slice(&self.y.as_flattened()[..n]);
        rhs.eval(rhs.t + h, &self.end.x, &mut self.end.f)?;
        put_values(&mut self.k, 12, &self.end.f);
        // the error as in `dop853.f`: the 5th-order estimate, divided by
        // a blend with the 3rd-order one, `h·e5² / √((e5² + e3²/100)·n)`
        for (e, kb) in self.err.iter_mut().zip(&self.k) {
            sum(tab::E5, kb).store(&mut e[1]);
        }
        // each state weighed as by `Adaptive::weight`, `atol + rtol·max(|x0|,
        // |x1|, mean)`, two at a time; the squares added state by state in
        // order (the same bits as the loop over states)
        let (atol, rtol) = (Lanes::splat(self.adapt.atol), Lanes::splat(self.adapt.rtol));
        let mean = self.adapt.mean();
        // one per state on a noisy machine, none on an ideal one
        let mean = if mean.len() == n { mean } else { &[] };
        let mut means = mean.chunks(2);
        let (mut e5, mut e3) = (0.0, 0.0);
        let blocks = self.err.iter().zip(&self.x).zip(&self.y).enumerate();
        for (b, ((e, x0), x1)) in blocks {
            let mut m = Lanes::load(x0).abs().max(Lanes::load(x1).abs());
            if let Some(c) = means.next() {
                m = m.max(Lanes::load(&[c[0], c.get(1).copied().unwrap_or(0.0)]));
            }
            let sk = atol.add(rtol.mul(m));
            let [a3, a5] = e.map(|a| Lanes::load(&a).div(sk));
            let (s5, s3) = (a5.mul(a5).pair(), a3.mul(a3).pair());
            for l in 0..(n - 2 * b).min(2) {
                e5 += s5[l];
                e3 += s3[l];
            }
        }
        let err = if n == 0 || e5 == 0.0 {
            0.0
        } else {
            let deno = e5 + 0.01 * e3;
            h.abs() * e5 / (deno * n as f64).sqrt()
        };
        self.adapt.judge(rhs, h, err)
    }

    fn accept(&mut self, cur: &mut State) {
        std::mem::swap(cur, &mut self.end);
    }

    /// The extension of order 7 (`dop853.f`'s `CONTD8`): once per step the
    /// three further stages and the polynomial's coefficients, then the
    /// polynomial in `theta`.
    fn interpolate(
        &mut self,
        rhs: &mut Rhs,
        cur: &State,
        theta: f64,
        h: f64,
        out: &mut [f64],
    ) -> Result<(), RunError> {
        let n = cur.x.len();
        if !self.extended {
            self.stage::<13>(rhs, h)?;
            self.stage::<14>(rhs, h)?;
            self.stage::<15>(rhs, h)?;
            self.cont_row::<0>(h);
            self.cont_row::<1>(h);
            self.cont_row::<2>(h);
            self.cont_row::<3>(h);
            let (hv, two) = (Lanes::splat(h), Lanes::splat(2.0));
            let blocks = self.cont.iter_mut().zip(&self.k).zip(&self.x).zip(&self.y);
            for (((c, kb), xb), yb) in blocks {
                let (y0, y1) = (Lanes::load(xb), Lanes::load(yb));
                let (f0, f1) = (Lanes::load(&kb[0]), Lanes::load(&kb[12]));
                let dy = y1.sub(y0);
                dy.store(&mut c[0]);
                hv.mul(f0).sub(dy).store(&mut c[1]);
                two.mul(dy).sub(hv.mul(f1.add(f0))).store(&mut c[2]);
            }
            self.extended = true;
        }
        let (th, s1) = (Lanes::splat(theta), Lanes::splat(1.0 - theta));
        let out = &mut out[..n];
        let blocks = self.cont.iter().zip(&self.x).zip(out.chunks_mut(2));
        for ((c, xb), o) in blocks {
            let c = |m: usize| Lanes::load(&c[m]);
            let p = c(5).add(th.mul(c(6)));
            let p = c(4).add(s1.mul(p));
            let p = c(3).add(th.mul(p));
            let p = c(2).add(s1.mul(p));
            let p = c(1).add(th.mul(p));
            let p = c(0).add(s1.mul(p));
            let v = Lanes::load(xb).add(th.mul(p)).pair();
            for (o, v) in o.iter_mut().zip(v) {
                *o = v;
            }
        }
        Ok(())
    }

    fn restart(&mut self, why: Restart) {
        self.adapt.restart(why);
    }
}

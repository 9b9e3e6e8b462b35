//! Butcher tableaux, as cited data.

/// Classical Runge–Kutta of order 4 (Kutta 1901; Hairer, Nørsett & Wanner,
/// *Solving ODEs I*, 2nd ed., Table II.1.1): stages at 0, ½, ½, 1 with
/// weights ⅙, ⅓, ⅓, ⅙.
pub const RK4_WEIGHTS: [f64; 4] = [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0];

/// Dormand & Prince (1980), "A family of embedded Runge–Kutta formulae",
/// J. Comp. Appl. Math. 6: the 5(4) pair DOPRI5 as in Hairer, Nørsett &
/// Wanner, Table II.5.2 and their code `dopri5.f`.
pub mod dp {
    /// Nodes `c2..c7`.
    pub const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
    /// The matrix `A`, row `i` the stage `i + 1` (row 7 = the 5th-order
    /// weights `b`, FSAL).
    pub const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ];
    /// Error weights `b − b̂` (5th minus embedded 4th order), `e1..e7`.
    pub const E: [f64; 7] = [
        71.0 / 57600.0,
        0.0,
        -71.0 / 16695.0,
        71.0 / 1920.0,
        -17253.0 / 339200.0,
        22.0 / 525.0,
        -1.0 / 40.0,
    ];
    /// Dense-output coefficients `d1..d7` of `dopri5.f` (Shampine 1986),
    /// giving a continuous extension of order 4.
    pub const D: [f64; 7] = [
        -12715105075.0 / 11282082432.0,
        0.0,
        87487479700.0 / 32700410799.0,
        -10690763975.0 / 1880347072.0,
        701980252875.0 / 199316789632.0,
        -1453857185.0 / 822651844.0,
        69997945.0 / 29380423.0,
    ];
    /// Step-size controller (Hairer et al. §II.4): safety factor.
    pub const SAFETY: f64 = 0.9;
    /// Largest growth of the step after an accepted step.
    pub const FAC_MAX: f64 = 10.0;
    /// Largest shrink of the step.
    pub const FAC_MIN: f64 = 0.2;
}

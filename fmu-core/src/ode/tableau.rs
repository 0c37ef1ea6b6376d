//! The coefficients of the explicit embedded pairs: the Butcher [`Tableau`], the
//! Runge–Kutta–Nyström position coefficients [`Nystrom`], and the built-in pairs [`DOPRI5`],
//! [`BS32`], [`RKN32`] and [`KN32`], each also as a constant the specialized stepper sees at
//! compile time.

/// Butcher tableau of an explicit embedded pair with at most 7 stages.
#[derive(Debug)]
pub struct Tableau {
    /// Name used in logs, e.g. "Dormand-Prince 5(4)".
    pub name: &'static str,
    /// Number of stages.
    pub stages: usize,
    /// Strictly lower-triangular coefficient matrix.
    pub a: [[f64; 7]; 7],
    /// Weights of the propagated solution.
    pub b: [f64; 7],
    /// Weights of the error estimate: b − b̂.
    pub e: [f64; 7],
    /// Nodes.
    pub c: [f64; 7],
    /// Order of the propagated solution.
    pub order: u32,
    /// Order of the embedded solution (the error estimate is O(h^(embedded_order+1))).
    pub embedded_order: u32,
    /// First same as last: the last stage is f(t + h, x_new).
    pub fsal: bool,
    /// The Runge–Kutta–Nyström coefficients of the positions, for a pair that integrates a
    /// mechanical system ([`OdeSystem::POSITIONS`]) as a second-order one; None for a pair that
    /// treats every state alike.
    ///
    /// [`OdeSystem::POSITIONS`]: super::OdeSystem::POSITIONS
    pub nystrom: Option<Nystrom>,
}

/// How a Runge–Kutta–Nyström pair moves the positions q of a system q' = v, v' = a(t, q, v)
/// (the velocities v and any other states follow the first-order coefficients `a`, `b`, `e` of
/// the [`Tableau`]): stage i is at the position Q_i = q + c_i h v + h² Σ_j ā_ij a_j, where a_j
/// are the stages' accelerations, and the new position is q + h v + h² Σ_j b̄_j a_j.
#[derive(Debug)]
pub struct Nystrom {
    /// ā, strictly lower triangular.
    pub abar: [[f64; 7]; 7],
    /// b̄: weights of the new position.
    pub bbar: [f64; 7],
}

/// Dormand–Prince 5(4) (Hairer, Nørsett, Wanner, Solving ODE I, Table 5.2), FSAL, 7 stages,
/// 6 new right-hand-side evaluations per accepted step.
pub static DOPRI5: Tableau = DOPRI5_TAB;

/// The coefficients of [`DOPRI5`] as a constant, so that the stepper specialized for it sees them
/// at compile time (zero entries drop out, the stage loops unroll).
pub(super) const DOPRI5_TAB: Tableau = Tableau {
    name: "Dormand-Prince 5(4)",
    stages: 7,
    a: [
        [0.0; 7],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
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
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
            0.0,
        ],
    ],
    b: [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ],
    e: [
        35.0 / 384.0 - 5179.0 / 57600.0,
        0.0,
        500.0 / 1113.0 - 7571.0 / 16695.0,
        125.0 / 192.0 - 393.0 / 640.0,
        -2187.0 / 6784.0 + 92097.0 / 339200.0,
        11.0 / 84.0 - 187.0 / 2100.0,
        -1.0 / 40.0,
    ],
    c: [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    order: 5,
    embedded_order: 4,
    fsal: true,
    nystrom: None,
};

/// Bogacki–Shampine 3(2), FSAL, 4 stages, 3 new right-hand-side evaluations per accepted step.
/// Cheaper than [`DOPRI5`] at loose and moderate tolerances.
pub static BS32: Tableau = BS32_TAB;

/// The coefficients of [`BS32`] as a constant (see [`DOPRI5_TAB`]).
pub(super) const BS32_TAB: Tableau = Tableau {
    name: "Bogacki-Shampine 3(2)",
    stages: 4,
    a: [
        [0.0; 7],
        [1.0 / 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 3.0 / 4.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
        [0.0; 7],
        [0.0; 7],
        [0.0; 7],
    ],
    b: [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
    e: [
        2.0 / 9.0 - 7.0 / 24.0,
        1.0 / 3.0 - 1.0 / 4.0,
        4.0 / 9.0 - 1.0 / 3.0,
        -1.0 / 8.0,
        0.0,
        0.0,
        0.0,
    ],
    c: [0.0, 1.0 / 2.0, 3.0 / 4.0, 1.0, 0.0, 0.0, 0.0],
    order: 3,
    embedded_order: 2,
    fsal: true,
    nystrom: None,
};

/// A Runge–Kutta–Nyström 3(2) pair, FSAL, 4 stages, whose stages 2 and 3 sit at one position,
/// for a mechanical system q' = v, v' = a(t, q, v) ([`OdeSystem::POSITIONS`]). Where evaluating a
/// depends mostly on the position (the mass matrix and its factorization, the kinematics), the
/// third stage costs the velocity terms and a solve, so a step costs two position evaluations
/// instead of Bogacki–Shampine's three (and, with the first stage's solve at the cached state,
/// four solves in both).
///
/// The coefficients (derived in docs/DESIGN.md, checked in the tests): nodes c = (0, 2/3, 2/3, 1);
/// positions Q_2 = Q_3 = q + (2/3) h v + (2/9) h² a_1 and q_new = q + h v + h² (a_1/4 + a_2/8 +
/// a_3/8), which for a = a(q) is the classical two-stage RKN method of order 3; velocities by
/// Nyström's third-order Runge–Kutta weights, v_2 = v + (2/3) h a_1, v_3 = v + (2/3) h a_2,
/// v_new = v + h (a_1/4 + 3 a_2/8 + 3 a_3/8). The embedded second-order solution takes v̂ = v + h
/// (5 a_1/16 + 9 a_2/32 + 9 a_3/32 + a_4/8), with a_4 the FSAL stage at the new state (the same
/// leading error coefficient as Bogacki–Shampine's estimate); the positions' error estimate is
/// h Σ_j (b_j − b̂_j) v_j over the stage velocities, as for a first-order pair.
///
/// [`OdeSystem::POSITIONS`]: super::OdeSystem::POSITIONS
pub static RKN32: Tableau = RKN32_TAB;

/// The coefficients of [`RKN32`] as a constant (see [`DOPRI5_TAB`]).
pub(super) const RKN32_TAB: Tableau = Tableau {
    name: "Runge-Kutta-Nystrom 3(2)",
    stages: 4,
    a: [
        [0.0; 7],
        [2.0 / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 2.0 / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [1.0 / 4.0, 3.0 / 8.0, 3.0 / 8.0, 0.0, 0.0, 0.0, 0.0],
        [0.0; 7],
        [0.0; 7],
        [0.0; 7],
    ],
    b: [1.0 / 4.0, 3.0 / 8.0, 3.0 / 8.0, 0.0, 0.0, 0.0, 0.0],
    e: [
        1.0 / 4.0 - 5.0 / 16.0,
        3.0 / 8.0 - 9.0 / 32.0,
        3.0 / 8.0 - 9.0 / 32.0,
        -1.0 / 8.0,
        0.0,
        0.0,
        0.0,
    ],
    c: [0.0, 2.0 / 3.0, 2.0 / 3.0, 1.0, 0.0, 0.0, 0.0],
    order: 3,
    embedded_order: 2,
    fsal: true,
    nystrom: Some(Nystrom {
        abar: [
            [0.0; 7],
            [2.0 / 9.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [2.0 / 9.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [1.0 / 4.0, 1.0 / 8.0, 1.0 / 8.0, 0.0, 0.0, 0.0, 0.0],
            [0.0; 7],
            [0.0; 7],
            [0.0; 7],
        ],
        bbar: [1.0 / 4.0, 1.0 / 8.0, 1.0 / 8.0, 0.0, 0.0, 0.0, 0.0],
    }),
};

/// Kutta's third-order Runge–Kutta method in Nyström form, with an embedded second-order
/// solution: a 3(2) pair of 3 stages, not FSAL, whose last stage sits at the position of the new
/// state, for a mechanical system q' = v, v' = a(t, q, v) ([`OdeSystem::POSITIONS`]).
///
/// The third stage is at (q_new, v_3) and the next step's first stage at (q_new, v_new): where an
/// evaluation depends mostly on the position (the mass matrix and its factorization, the
/// kinematics), that first stage costs the velocity terms and a solve. A step then costs two
/// position evaluations, one velocity update and three solves, as a step of [`RKN32`] within one
/// call does; but where the inputs change at every call (a co-simulation step), [`RKN32`]'s
/// first stage is its FSAL stage again with the new inputs (a further partial evaluation and a
/// fourth solve), and this pair's is not: it is evaluated when the step starts, with whatever
/// inputs hold then, so new inputs do not make it be evaluated twice.
///
/// The coefficients (derived in docs/DESIGN.md, checked in the tests): nodes c = (0, 1/2, 1);
/// velocities by Kutta's weights, v_2 = v + h a_1 / 2, v_3 = v + h (2 a_2 − a_1), v_new = v +
/// h (a_1 + 4 a_2 + a_3)/6; positions Q_2 = q + h v / 2 + h² a_1 / 8 and Q_3 = q_new = q + h v +
/// h² (a_1/6 + a_2/3). The embedded solution v̂ = v + h (a_1 + 10 a_2 + a_3)/12 is of second order,
/// with the same magnitude of leading error coefficient as Bogacki–Shampine's estimate (1/48 for a
/// quadrature);
/// the positions' error estimate is h Σ_j (b_j − b̂_j) v_j over the stage velocities, as for a
/// first-order pair.
///
/// [`OdeSystem::POSITIONS`]: super::OdeSystem::POSITIONS
pub static KN32: Tableau = KN32_TAB;

/// The coefficients of [`KN32`] as a constant (see [`DOPRI5_TAB`]).
pub(super) const KN32_TAB: Tableau = Tableau {
    name: "Kutta-Nystrom 3(2)",
    stages: 3,
    a: [
        [0.0; 7],
        [1.0 / 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [-1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0; 7],
        [0.0; 7],
        [0.0; 7],
        [0.0; 7],
    ],
    b: [1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0, 0.0, 0.0, 0.0, 0.0],
    e: [
        1.0 / 6.0 - 1.0 / 12.0,
        2.0 / 3.0 - 5.0 / 6.0,
        1.0 / 6.0 - 1.0 / 12.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ],
    c: [0.0, 1.0 / 2.0, 1.0, 0.0, 0.0, 0.0, 0.0],
    order: 3,
    embedded_order: 2,
    fsal: false,
    nystrom: Some(Nystrom {
        abar: [
            [0.0; 7],
            [1.0 / 8.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [1.0 / 6.0, 1.0 / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [0.0; 7],
            [0.0; 7],
            [0.0; 7],
            [0.0; 7],
        ],
        bbar: [1.0 / 6.0, 1.0 / 3.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    }),
};

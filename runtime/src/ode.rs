//! An adaptive Dormand-Prince 8(5,3) integrator (Hairer's DOP853) with order-seven dense
//! output, and root location on it.
//!
//! The state is a fixed-size matrix (the simulator uses `[q dq]` as an `N x 2` matrix), so
//! nothing allocates. Events are located by the caller on the dense output of each accepted
//! step ([`DormandPrince::dense`]) with [`locate_root`], which is what makes a guard crossing
//! inside a long step exact rather than a step end.

use nalgebra::SMatrix;

/// A right-hand side `dx/dt = f(t, x)`.
pub trait OdeSystem<const R: usize, const C: usize> {
    /// Why `f` could not be evaluated.
    type Error;
    /// `f(t, x)`.
    fn derivative(&mut self, t: f64, x: &SMatrix<f64, R, C>) -> Result<SMatrix<f64, R, C>, Self::Error>;
}

/// Error control and step limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntegratorConfig {
    /// Relative tolerance of the local error.
    pub rtol: f64,
    /// Absolute tolerance of the local error.
    pub atol: f64,
    /// Largest step (s); also bounds how far an event can hide inside one step.
    pub max_step: f64,
    /// Smallest step before the integration is declared stuck (s).
    pub min_step: f64,
}

impl Default for IntegratorConfig {
    /// `rtol = atol = 1e-10`: the accuracy the walking benchmarks and tests ask for.
    fn default() -> Self {
        Self { rtol: 1e-10, atol: 1e-10, max_step: 0.05, min_step: 1e-14 }
    }
}

/// Why integration stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OdeError<E> {
    /// The right-hand side failed.
    #[error("right-hand side failed at t = {t}")]
    System {
        /// Time of the failing evaluation.
        t: f64,
        /// The system's error.
        error: E,
    },
    /// The step size fell below the minimum (a singularity or a stiff region).
    #[error("step size {h:e} below the minimum at t = {t}")]
    StepTooSmall {
        /// Time reached.
        t: f64,
        /// The step size asked for.
        h: f64,
    },
    /// The state became NaN or infinite.
    #[error("non-finite state at t = {t}")]
    NonFinite {
        /// Time reached.
        t: f64,
    },
}

// Dormand and Prince's 8(5,3) pair with its order-7 continuous extension, as in Hairer's
// DOP853 (Hairer, Norsett and Wanner, Solving ODEs I, 2nd ed., sec. II.10). Stages 14-16
// serve only the dense output.
const C2: f64 = 0.526001519587677318785587544488e-01;
const C3: f64 = 0.789002279381515978178381316732e-01;
const C4: f64 = 0.118350341907227396726757197510e+00;
const C5: f64 = 0.281649658092772603273242802490e+00;
const C6: f64 = 0.333333333333333333333333333333e+00;
const C7: f64 = 0.25e+00;
const C8: f64 = 0.307692307692307692307692307692e+00;
const C9: f64 = 0.651282051282051282051282051282e+00;
const C10: f64 = 0.6e+00;
const C11: f64 = 0.857142857142857142857142857142e+00;
const C14: f64 = 0.1e+00;
const C15: f64 = 0.2e+00;
const C16: f64 = 0.777777777777777777777777777778e+00;

const B1: f64 = 5.42937341165687622380535766363e-2;
const B6: f64 = 4.45031289275240888144113950566e0;
const B7: f64 = 1.89151789931450038304281599044e0;
const B8: f64 = -5.8012039600105847814672114227e0;
const B9: f64 = 3.1116436695781989440891606237e-1;
const B10: f64 = -1.52160949662516078556178806805e-1;
const B11: f64 = 2.01365400804030348374776537501e-1;
const B12: f64 = 4.47106157277725905176885569043e-2;

const BHH1: f64 = 0.244094488188976377952755905512e+00;
const BHH2: f64 = 0.733846688281611857341361741547e+00;
const BHH3: f64 = 0.220588235294117647058823529412e-01;

const ER1: f64 = 0.1312004499419488073250102996e-01;
const ER6: f64 = -0.1225156446376204440720569753e+01;
const ER7: f64 = -0.4957589496572501915214079952e+00;
const ER8: f64 = 0.1664377182454986536961530415e+01;
const ER9: f64 = -0.3503288487499736816886487290e+00;
const ER10: f64 = 0.3341791187130174790297318841e+00;
const ER11: f64 = 0.8192320648511571246570742613e-01;
const ER12: f64 = -0.2235530786388629525884427845e-01;

const A21: f64 = 5.26001519587677318785587544488e-2;
const A31: f64 = 1.97250569845378994544595329183e-2;
const A32: f64 = 5.91751709536136983633785987549e-2;
const A41: f64 = 2.95875854768068491816892993775e-2;
const A43: f64 = 8.87627564304205475450678981324e-2;
const A51: f64 = 2.41365134159266685502369798665e-1;
const A53: f64 = -8.84549479328286085344864962717e-1;
const A54: f64 = 9.24834003261792003115737966543e-1;
const A61: f64 = 3.7037037037037037037037037037e-2;
const A64: f64 = 1.70828608729473871279604482173e-1;
const A65: f64 = 1.25467687566822425016691814123e-1;
const A71: f64 = 3.7109375e-2;
const A74: f64 = 1.70252211019544039314978060272e-1;
const A75: f64 = 6.02165389804559606850219397283e-2;
const A76: f64 = -1.7578125e-2;
const A81: f64 = 3.70920001185047927108779319836e-2;
const A84: f64 = 1.70383925712239993810214054705e-1;
const A85: f64 = 1.07262030446373284651809199168e-1;
const A86: f64 = -1.53194377486244017527936158236e-2;
const A87: f64 = 8.27378916381402288758473766002e-3;
const A91: f64 = 6.24110958716075717114429577812e-1;
const A94: f64 = -3.36089262944694129406857109825e0;
const A95: f64 = -8.68219346841726006818189891453e-1;
const A96: f64 = 2.75920996994467083049415600797e1;
const A97: f64 = 2.01540675504778934086186788979e1;
const A98: f64 = -4.34898841810699588477366255144e1;
const A101: f64 = 4.77662536438264365890433908527e-1;
const A104: f64 = -2.48811461997166764192642586468e0;
const A105: f64 = -5.90290826836842996371446475743e-1;
const A106: f64 = 2.12300514481811942347288949897e1;
const A107: f64 = 1.52792336328824235832596922938e1;
const A108: f64 = -3.32882109689848629194453265587e1;
const A109: f64 = -2.03312017085086261358222928593e-2;
const A111: f64 = -9.3714243008598732571704021658e-1;
const A114: f64 = 5.18637242884406370830023853209e0;
const A115: f64 = 1.09143734899672957818500254654e0;
const A116: f64 = -8.14978701074692612513997267357e0;
const A117: f64 = -1.85200656599969598641566180701e1;
const A118: f64 = 2.27394870993505042818970056734e1;
const A119: f64 = 2.49360555267965238987089396762e0;
const A1110: f64 = -3.0467644718982195003823669022e0;
const A121: f64 = 2.27331014751653820792359768449e0;
const A124: f64 = -1.05344954667372501984066689879e1;
const A125: f64 = -2.00087205822486249909675718444e0;
const A126: f64 = -1.79589318631187989172765950534e1;
const A127: f64 = 2.79488845294199600508499808837e1;
const A128: f64 = -2.85899827713502369474065508674e0;
const A129: f64 = -8.87285693353062954433549289258e0;
const A1210: f64 = 1.23605671757943030647266201528e1;
const A1211: f64 = 6.43392746015763530355970484046e-1;

const A141: f64 = 5.61675022830479523392909219681e-2;
const A147: f64 = 2.53500210216624811088794765333e-1;
const A148: f64 = -2.46239037470802489917441475441e-1;
const A149: f64 = -1.24191423263816360469010140626e-1;
const A1410: f64 = 1.5329179827876569731206322685e-1;
const A1411: f64 = 8.20105229563468988491666602057e-3;
const A1412: f64 = 7.56789766054569976138603589584e-3;
const A1413: f64 = -8.298e-3;
const A151: f64 = 3.18346481635021405060768473261e-2;
const A156: f64 = 2.83009096723667755288322961402e-2;
const A157: f64 = 5.35419883074385676223797384372e-2;
const A158: f64 = -5.49237485713909884646569340306e-2;
const A1511: f64 = -1.08347328697249322858509316994e-4;
const A1512: f64 = 3.82571090835658412954920192323e-4;
const A1513: f64 = -3.40465008687404560802977114492e-4;
const A1514: f64 = 1.41312443674632500278074618366e-1;
const A161: f64 = -4.28896301583791923408573538692e-1;
const A166: f64 = -4.69762141536116384314449447206e0;
const A167: f64 = 7.68342119606259904184240953878e0;
const A168: f64 = 4.06898981839711007970213554331e0;
const A169: f64 = 3.56727187455281109270669543021e-1;
const A1613: f64 = -1.39902416515901462129418009734e-3;
const A1614: f64 = 2.9475147891527723389556272149e0;
const A1615: f64 = -9.15095847217987001081870187138e0;

/// Dense-output weights: row `i` gives coefficient `i + 4` of the interpolant from stages
/// 1, 6, 7, 8, 9, 10, 11, 12, 13 (the derivative at the step's end), 14, 15 and 16.
const DENSE: [[f64; 12]; 4] = [
    [
        -0.84289382761090128651353491142e+01,
        0.56671495351937776962531783590e+00,
        -0.30689499459498916912797304727e+01,
        0.23846676565120698287728149680e+01,
        0.21170345824450282767155149946e+01,
        -0.87139158377797299206789907490e+00,
        0.22404374302607882758541771650e+01,
        0.63157877876946881815570249290e+00,
        -0.88990336451333310820698117400e-01,
        0.18148505520854727256656404962e+02,
        -0.91946323924783554000451984436e+01,
        -0.44360363875948939664310572000e+01,
    ],
    [
        0.10427508642579134603413151009e+02,
        0.24228349177525818288430175319e+03,
        0.16520045171727028198505394887e+03,
        -0.37454675472269020279518312152e+03,
        -0.22113666853125306036270938578e+02,
        0.77334326684722638389603898808e+01,
        -0.30674084731089398182061213626e+02,
        -0.93321305264302278729567221706e+01,
        0.15697238121770843886131091075e+02,
        -0.31139403219565177677282850411e+02,
        -0.93529243588444783865713862664e+01,
        0.35816841486394083752465898540e+02,
    ],
    [
        0.19985053242002433820987653617e+02,
        -0.38703730874935176555105901742e+03,
        -0.18917813819516756882830838328e+03,
        0.52780815920542364900561016686e+03,
        -0.11573902539959630126141871134e+02,
        0.68812326946963000169666922661e+01,
        -0.10006050966910838403183860980e+01,
        0.77771377980534432092869265740e+00,
        -0.27782057523535084065932004339e+01,
        -0.60196695231264120758267380846e+02,
        0.84320405506677161018159903784e+02,
        0.11992291136182789328035130030e+02,
    ],
    [
        -0.25693933462703749003312586129e+02,
        -0.15418974869023643374053993627e+03,
        -0.23152937917604549567536039109e+03,
        0.35763911791061412378285349910e+03,
        0.93405324183624310003907691704e+02,
        -0.37458323136451633156875139351e+02,
        0.10409964950896230045147246184e+03,
        0.29840293426660503123344363579e+02,
        -0.43533456590011143754432175058e+02,
        0.96324553959188282948394950600e+02,
        -0.39177261675615439165231486172e+02,
        -0.14972683625798562581422125276e+03,
    ],
];

/// The continuous extension of the last accepted step, of order seven.
#[derive(Debug, Clone, Copy)]
struct Dense<const R: usize, const C: usize> {
    t0: f64,
    h: f64,
    r: [SMatrix<f64, R, C>; 8],
}

/// Counters of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Right-hand-side evaluations.
    pub evaluations: usize,
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
}

/// The integrator's state between steps.
#[derive(Debug, Clone)]
pub struct DormandPrince<const R: usize, const C: usize> {
    config: IntegratorConfig,
    t: f64,
    x: SMatrix<f64, R, C>,
    f: SMatrix<f64, R, C>,
    h: f64,
    dense: Dense<R, C>,
    stats: Stats,
}

impl<const R: usize, const C: usize> DormandPrince<R, C> {
    /// Starts at `(t0, x0)`, choosing the first step from the local behaviour of `f`.
    pub fn new<S: OdeSystem<R, C>>(
        system: &mut S,
        t0: f64,
        x0: SMatrix<f64, R, C>,
        config: IntegratorConfig,
    ) -> Result<Self, OdeError<S::Error>> {
        let mut stats = Stats::default();
        let f = Self::eval(system, t0, &x0, &mut stats)?;
        let mut me = Self { config, t: t0, x: x0, f, h: 0.0, dense: Dense { t0, h: 0.0, r: [x0; 8] }, stats };
        me.h = me.initial_step(system)?;
        Ok(me)
    }

    /// Restarts from a new state (after an impact), keeping the step size and counters.
    pub fn restart<S: OdeSystem<R, C>>(&mut self, system: &mut S, t: f64, x: SMatrix<f64, R, C>) -> Result<(), OdeError<S::Error>> {
        self.f = Self::eval(system, t, &x, &mut self.stats)?;
        self.t = t;
        self.x = x;
        self.dense = Dense { t0: t, h: 0.0, r: [x; 8] };
        Ok(())
    }

    /// Current time.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Current state.
    pub fn x(&self) -> &SMatrix<f64, R, C> {
        &self.x
    }

    /// `f(t, x)` at the current state (kept for the next step: first same as last).
    pub fn derivative(&self) -> &SMatrix<f64, R, C> {
        &self.f
    }

    /// Counters so far.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Start of the last accepted step.
    pub fn step_start(&self) -> f64 {
        self.dense.t0
    }

    fn eval<S: OdeSystem<R, C>>(
        system: &mut S,
        t: f64,
        x: &SMatrix<f64, R, C>,
        stats: &mut Stats,
    ) -> Result<SMatrix<f64, R, C>, OdeError<S::Error>> {
        stats.evaluations += 1;
        system.derivative(t, x).map_err(|error| OdeError::System { t, error })
    }

    fn scaled_norm(&self, v: &SMatrix<f64, R, C>, a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
        let mut sum = 0.0;
        for i in 0..R * C {
            let scale = self.config.atol + self.config.rtol * a[i].abs().max(b[i].abs());
            sum += (v[i] / scale).powi(2);
        }
        (sum / (R * C) as f64).sqrt()
    }

    /// Hairer's starting step: an Euler probe of the second derivative.
    fn initial_step<S: OdeSystem<R, C>>(&mut self, system: &mut S) -> Result<f64, OdeError<S::Error>> {
        let x0 = self.x;
        let d0 = self.scaled_norm(&x0, &x0, &x0);
        let d1 = self.scaled_norm(&self.f, &x0, &x0);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
        let h0 = h0.min(self.config.max_step);
        let x1 = x0 + self.f * h0;
        let f1 = Self::eval(system, self.t + h0, &x1, &mut self.stats)?;
        let d2 = self.scaled_norm(&(f1 - self.f), &x0, &x0) / h0;
        let h1 = if d1.max(d2) <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / d1.max(d2)).powf(1.0 / 8.0) };
        Ok((100.0 * h0).min(h1).min(self.config.max_step))
    }

    /// Takes one accepted step, ending no later than `t_end`.
    pub fn step<S: OdeSystem<R, C>>(&mut self, system: &mut S, t_end: f64) -> Result<(), OdeError<S::Error>> {
        let mut rejected_last = false;
        loop {
            let h = self.h.min(t_end - self.t).min(self.config.max_step);
            if h < self.config.min_step {
                return Err(OdeError::StepTooSmall { t: self.t, h });
            }
            let (t, x, k1) = (self.t, self.x, self.f);
            let stats = &mut self.stats;
            let mut stage = |c: f64, increment: SMatrix<f64, R, C>| Self::eval(system, t + c * h, &(x + increment * h), stats);
            let k2 = stage(C2, k1 * A21)?;
            let k3 = stage(C3, k1 * A31 + k2 * A32)?;
            let k4 = stage(C4, k1 * A41 + k3 * A43)?;
            let k5 = stage(C5, k1 * A51 + k3 * A53 + k4 * A54)?;
            let k6 = stage(C6, k1 * A61 + k4 * A64 + k5 * A65)?;
            let k7 = stage(C7, k1 * A71 + k4 * A74 + k5 * A75 + k6 * A76)?;
            let k8 = stage(C8, k1 * A81 + k4 * A84 + k5 * A85 + k6 * A86 + k7 * A87)?;
            let k9 = stage(C9, k1 * A91 + k4 * A94 + k5 * A95 + k6 * A96 + k7 * A97 + k8 * A98)?;
            let k10 = stage(C10, k1 * A101 + k4 * A104 + k5 * A105 + k6 * A106 + k7 * A107 + k8 * A108 + k9 * A109)?;
            let k11 =
                stage(C11, k1 * A111 + k4 * A114 + k5 * A115 + k6 * A116 + k7 * A117 + k8 * A118 + k9 * A119 + k10 * A1110)?;
            let k12 = stage(
                1.0,
                k1 * A121 + k4 * A124 + k5 * A125 + k6 * A126 + k7 * A127 + k8 * A128 + k9 * A129 + k10 * A1210 + k11 * A1211,
            )?;
            let slope = k1 * B1 + k6 * B6 + k7 * B7 + k8 * B8 + k9 * B9 + k10 * B10 + k11 * B11 + k12 * B12;
            let x_new = x + slope * h;
            // The fifth-order estimate, damped by the third-order one where that is smaller
            // (Hairer's stretched error estimate).
            let third = slope - k1 * BHH1 - k9 * BHH2 - k12 * BHH3;
            let fifth = k1 * ER1 + k6 * ER6 + k7 * ER7 + k8 * ER8 + k9 * ER9 + k10 * ER10 + k11 * ER11 + k12 * ER12;
            let (e5, e3) = (self.scaled_sum(&fifth, &x, &x_new), self.scaled_sum(&third, &x, &x_new));
            let denominator = if e5 + 0.01 * e3 > 0.0 { e5 + 0.01 * e3 } else { 1.0 };
            let err = h * e5 / (denominator * (R * C) as f64).sqrt();
            if !err.is_finite() || !x_new.iter().all(|v| v.is_finite()) {
                if !x.iter().all(|v| v.is_finite()) {
                    return Err(OdeError::NonFinite { t });
                }
                self.stats.rejected += 1;
                self.h = h * 0.1;
                rejected_last = true;
                continue;
            }
            // Step-size factor with the usual safety factor and Hairer's limits.
            let factor = (0.9 * err.powf(-1.0 / 8.0)).clamp(0.333, if rejected_last { 1.0 } else { 6.0 });
            if err <= 1.0 {
                let k13 = Self::eval(system, t + h, &x_new, &mut self.stats)?;
                self.dense = self.continuous_extension(system, h, [k1, k6, k7, k8, k9, k10, k11, k12, k13], &x_new)?;
                self.t = t + h;
                self.x = x_new;
                self.f = k13;
                self.h = h * factor;
                self.stats.accepted += 1;
                return Ok(());
            }
            self.stats.rejected += 1;
            self.h = h * factor;
            rejected_last = true;
        }
    }

    /// `sum (v_i / scale_i)^2`, the scale from both ends of the step.
    fn scaled_sum(&self, v: &SMatrix<f64, R, C>, a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
        let mut sum = 0.0;
        for i in 0..R * C {
            let scale = self.config.atol + self.config.rtol * a[i].abs().max(b[i].abs());
            sum += (v[i] / scale).powi(2);
        }
        sum
    }

    /// The order-seven interpolant of the step just accepted, from its stages `k` (1, 6-13)
    /// and three more evaluations.
    fn continuous_extension<S: OdeSystem<R, C>>(
        &mut self,
        system: &mut S,
        h: f64,
        k: [SMatrix<f64, R, C>; 9],
        x_new: &SMatrix<f64, R, C>,
    ) -> Result<Dense<R, C>, OdeError<S::Error>> {
        let (t, x) = (self.t, self.x);
        let [k1, k6, k7, k8, k9, k10, k11, k12, k13] = k;
        let stats = &mut self.stats;
        let mut stage = |c: f64, increment: SMatrix<f64, R, C>| Self::eval(system, t + c * h, &(x + increment * h), stats);
        let k14 = stage(C14, k1 * A141 + k7 * A147 + k8 * A148 + k9 * A149 + k10 * A1410 + k11 * A1411 + k12 * A1412 + k13 * A1413)?;
        let k15 =
            stage(C15, k1 * A151 + k6 * A156 + k7 * A157 + k8 * A158 + k11 * A1511 + k12 * A1512 + k13 * A1513 + k14 * A1514)?;
        let k16 =
            stage(C16, k1 * A161 + k6 * A166 + k7 * A167 + k8 * A168 + k9 * A169 + k13 * A1613 + k14 * A1614 + k15 * A1615)?;
        let stages = [k1, k6, k7, k8, k9, k10, k11, k12, k13, k14, k15, k16];
        let difference = x_new - x;
        let bspl = k1 * h - difference;
        let mut r = [x, difference, bspl, difference - k13 * h - bspl, x, x, x, x];
        for (row, weights) in DENSE.iter().enumerate() {
            r[4 + row] = stages.iter().zip(weights).fold(SMatrix::zeros(), |sum, (k, w)| sum + k * *w) * h;
        }
        Ok(Dense { t0: t, h, r })
    }

    /// The state at `t` inside the last accepted step, from the order-seven interpolant.
    pub fn dense(&self, t: f64) -> SMatrix<f64, R, C> {
        let d = &self.dense;
        if d.h == 0.0 {
            return d.r[0];
        }
        let s = (t - d.t0) / d.h;
        let s1 = 1.0 - s;
        let r = &d.r;
        r[0] + (r[1] + (r[2] + (r[3] + (r[4] + (r[5] + (r[6] + r[7] * s) * s1) * s) * s1) * s) * s1) * s
    }
}

/// One classical fourth-order Runge-Kutta step of size `h` (fixed-step baseline for
/// benchmarks and for users who want a fixed grid).
pub fn rk4_step<S: OdeSystem<R, C>, const R: usize, const C: usize>(
    system: &mut S,
    t: f64,
    x: &SMatrix<f64, R, C>,
    h: f64,
) -> Result<SMatrix<f64, R, C>, S::Error> {
    let k1 = system.derivative(t, x)?;
    let k2 = system.derivative(t + 0.5 * h, &(x + k1 * (0.5 * h)))?;
    let k3 = system.derivative(t + 0.5 * h, &(x + k2 * (0.5 * h)))?;
    let k4 = system.derivative(t + h, &(x + k3 * h))?;
    Ok(x + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0))
}

/// Finds `t` in `[a, b]` with `f(t) = 0` given `f(a)` and `f(b)` of opposite signs, by the
/// Illinois variant of regula falsi with bisection safeguards; converges to a bracket of a
/// few ulps of `t`.
pub fn locate_root(mut f: impl FnMut(f64) -> f64, mut a: f64, mut b: f64, mut fa: f64, mut fb: f64) -> f64 {
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let mut side = 0i8;
    for _ in 0..200 {
        if (b - a).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs()).max(1e-300) {
            break;
        }
        let mut t = (a * fb - b * fa) / (fb - fa);
        if !(t > a.min(b) && t < a.max(b)) {
            t = 0.5 * (a + b);
        }
        let ft = f(t);
        if ft == 0.0 {
            return t;
        }
        if (ft > 0.0) == (fb > 0.0) {
            b = t;
            fb = ft;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = t;
            fa = ft;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    if fa.abs() < fb.abs() { a } else { b }
}

#[cfg(test)]
mod tests {
    use super::{DormandPrince, IntegratorConfig, OdeSystem, locate_root};
    use nalgebra::Vector2;
    use std::convert::Infallible;

    /// `x'' = -x`: `x = cos t` from `(1, 0)`.
    struct Oscillator;

    impl OdeSystem<2, 1> for Oscillator {
        type Error = Infallible;
        fn derivative(&mut self, _t: f64, x: &Vector2<f64>) -> Result<Vector2<f64>, Infallible> {
            Ok(Vector2::new(x[1], -x[0]))
        }
    }

    /// A ball falling from rest: `y'' = -g`.
    struct Ball;

    const G: f64 = 9.81;

    impl OdeSystem<2, 1> for Ball {
        type Error = Infallible;
        fn derivative(&mut self, _t: f64, x: &Vector2<f64>) -> Result<Vector2<f64>, Infallible> {
            Ok(Vector2::new(x[1], -G))
        }
    }

    fn oscillate(config: IntegratorConfig, t_end: f64) -> (f64, DormandPrince<2, 1>) {
        let mut ode = DormandPrince::new(&mut Oscillator, 0.0, Vector2::new(1.0, 0.0), config).expect("starts");
        while ode.t() < t_end {
            ode.step(&mut Oscillator, t_end).expect("steps");
        }
        ((ode.x()[0] - t_end.cos()).abs().max((ode.x()[1] + t_end.sin()).abs()), ode)
    }

    fn tolerance(tol: f64) -> IntegratorConfig {
        IntegratorConfig { rtol: tol, atol: tol, max_step: 10.0, min_step: 1e-14 }
    }

    #[test]
    fn harmonic_oscillator_error_follows_the_tolerance() {
        for tol in [1e-6, 1e-8, 1e-10, 1e-12] {
            let (error, _) = oscillate(tolerance(tol), 10.0);
            // Local control gives a global error within a small multiple of the tolerance.
            assert!(error < 50.0 * tol && error > 1e-3 * tol, "tol {tol:e}: error {error:e}");
        }
    }

    #[test]
    fn steps_grow_as_the_eighth_root_of_the_tolerance() {
        // An eighth-order method needs 10^(k/8) times the steps for a 10^k tighter tolerance:
        // 10^(6/8) = 5.6 from 1e-4 to 1e-10.
        let (_, loose) = oscillate(tolerance(1e-4), 40.0);
        let (_, tight) = oscillate(tolerance(1e-10), 40.0);
        let ratio = tight.stats().accepted as f64 / loose.stats().accepted as f64;
        assert!((ratio - 5.6).abs() < 1.2, "step ratio {ratio}");
    }

    #[test]
    fn fixed_steps_converge_at_eighth_order() {
        // With loose tolerances every step is accepted, so max_step sets h: halving it must
        // shrink the error about 2^8 = 256 times.
        let fixed = |h: f64| IntegratorConfig { rtol: 1.0, atol: 1.0, max_step: h, min_step: 1e-14 };
        let (e1, _) = oscillate(fixed(0.4), 8.0);
        let (e2, _) = oscillate(fixed(0.2), 8.0);
        let order = (e1 / e2).log2();
        assert!((order - 8.0).abs() < 0.6, "observed order {order} ({e1:e}, {e2:e})");
    }

    #[test]
    fn dense_output_converges_at_seventh_order() {
        // The interpolant's error in the middle of fixed steps shrinks 2^7 = 128 times per halving.
        let fixed = |h: f64| IntegratorConfig { rtol: 1.0, atol: 1.0, max_step: h, min_step: 1e-14 };
        let error = |h: f64| {
            let mut ode = DormandPrince::new(&mut Oscillator, 0.0, Vector2::new(1.0, 0.0), fixed(h)).expect("starts");
            let mut worst: f64 = 0.0;
            while ode.t() < 4.0 - 1e-12 {
                let t0 = ode.t();
                ode.step(&mut Oscillator, 4.0).expect("steps");
                let t = 0.5 * (t0 + ode.t());
                // Measured against the step's own start, so that only the interpolation counts.
                let local = ode.dense(t)[0] - (t0.cos() * (t - t0).cos() - t0.sin() * (t - t0).sin());
                worst = worst.max((local - (ode.dense(t0)[0] - t0.cos())).abs());
            }
            worst
        };
        let order = (error(0.8) / error(0.4)).log2();
        assert!(order > 6.5, "observed dense-output order {order}");
    }

    #[test]
    fn dense_output_is_accurate_inside_each_step() {
        let mut ode = DormandPrince::new(&mut Oscillator, 0.0, Vector2::new(1.0, 0.0), tolerance(1e-10)).expect("starts");
        let mut worst: f64 = 0.0;
        while ode.t() < 10.0 {
            let t0 = ode.t();
            ode.step(&mut Oscillator, 10.0).expect("steps");
            for k in 1..4 {
                let t = t0 + (ode.t() - t0) * f64::from(k) / 4.0;
                worst = worst.max((ode.dense(t)[0] - t.cos()).abs());
            }
        }
        assert!(worst < 1e-9, "dense output error {worst:e}");
    }

    #[test]
    fn falling_ball_impact_time_matches_the_closed_form() {
        let height = 2.0;
        let exact = (2.0 * height / G).sqrt();
        let mut ode = DormandPrince::new(&mut Ball, 0.0, Vector2::new(height, 0.0), tolerance(1e-10)).expect("starts");
        let hit = loop {
            let t0 = ode.t();
            let y0 = ode.dense(t0)[0];
            ode.step(&mut Ball, 10.0).expect("steps");
            let y1 = ode.x()[0];
            if y0 > 0.0 && y1 <= 0.0 {
                break locate_root(|t| ode.dense(t)[0], t0, ode.t(), y0, y1);
            }
        };
        assert!((hit - exact).abs() < 1e-12, "impact at {hit}, exact {exact}");
        assert!(ode.dense(hit)[0].abs() < 1e-12, "height at the event {}", ode.dense(hit)[0]);
    }

    #[test]
    fn rk4_converges_at_fourth_order() {
        let error = |h: f64| {
            let mut x = Vector2::new(1.0, 0.0);
            let steps = (2.0 / h).round() as usize;
            for k in 0..steps {
                x = super::rk4_step(&mut Oscillator, k as f64 * h, &x, h).expect("steps");
            }
            (x[0] - 2.0_f64.cos()).abs()
        };
        let order = (error(0.1) / error(0.05)).log2();
        assert!((order - 4.0).abs() < 0.3, "observed order {order}");
    }

    #[test]
    fn root_location_converges_to_machine_precision() {
        let root = locate_root(|t| t * t - 2.0, 0.0, 3.0, -2.0, 7.0);
        assert!((root - 2.0_f64.sqrt()).abs() <= 4.0 * f64::EPSILON * 2.0, "root {root}");
    }
}

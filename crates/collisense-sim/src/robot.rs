//! The simulated robot: rigid (1)/(5) or with flexible joints in Spong's reduced model
//! (13)-(17), integrated by fixed-step RK4 with the core's ABA; friction by a backward-Euler
//! impulse at the end of each step (see [`crate::friction`]).

use collisense_core::{JointVector, Model, Workspace, dynamics, linalg};
use collisense_model::Profile;
use nalgebra::SMatrix;

use crate::friction::{FrictionModel, implicit_impulse};

/// Joint-level parameters of the simulated robot (from the robot profile).
#[derive(Clone, Debug)]
pub struct JointParams<const N: usize> {
    /// `K_J` per joint [N m/rad]; all zero for a rigid robot.
    pub stiffness: JointVector<N>,
    /// `D_J` per joint [N m s/rad].
    pub damping: JointVector<N>,
    /// `B` per joint (reflected motor inertia) [kg m^2].
    pub motor_inertia: JointVector<N>,
    /// Gear ratios (for the harmonic-drive ripple and encoder resolution).
    pub gear_ratio: JointVector<N>,
    /// Motor-side friction `tau_F,theta` (for rigid robots: the `tau_F` of (1)).
    pub motor_friction: [FrictionModel; N],
    /// Link-side friction `tau_F,q` (13).
    pub link_friction: [FrictionModel; N],
}

impl<const N: usize> JointParams<N> {
    /// A rigid, frictionless robot.
    pub fn rigid() -> Self {
        JointParams {
            stiffness: JointVector::zeros(),
            damping: JointVector::zeros(),
            motor_inertia: JointVector::zeros(),
            gear_ratio: JointVector::from_element(1.0),
            motor_friction: [FrictionModel::default(); N],
            link_friction: [FrictionModel::default(); N],
        }
    }

    /// From a robot profile (flexible if any joint has a stiffness).
    pub fn from_profile(p: &Profile) -> Self {
        let mut j = Self::rigid();
        for (i, jp) in p.joints.iter().enumerate().take(N) {
            j.stiffness[i] = jp.stiffness;
            j.damping[i] = jp.damping;
            j.motor_inertia[i] = jp.motor_inertia;
            j.gear_ratio[i] = jp.gear_ratio;
            j.motor_friction[i] = jp.motor_friction.into();
            j.link_friction[i] = jp.link_friction.into();
        }
        j
    }

    /// The same parameters without any friction.
    pub fn without_friction(mut self) -> Self {
        self.motor_friction = [FrictionModel::default(); N];
        self.link_friction = [FrictionModel::default(); N];
        self
    }

    /// The same parameters with every joint rigid.
    pub fn rigidified(mut self) -> Self {
        self.stiffness = JointVector::zeros();
        self
    }

    /// True if the joints are elastic (any `K_J > 0`).
    pub fn is_flexible(&self, n: usize) -> bool {
        (0..n).any(|i| self.stiffness[i] > 0.0)
    }
}

/// The continuous state: link `(q, qd)` and, for flexible joints, motor `(theta, theta_dot)`
/// (equal to the link's for a rigid robot).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimState<const N: usize> {
    /// Link position.
    pub q: JointVector<N>,
    /// Link velocity.
    pub qd: JointVector<N>,
    /// Motor position (link side).
    pub theta: JointVector<N>,
    /// Motor velocity.
    pub theta_dot: JointVector<N>,
}

impl<const N: usize> SimState<N> {
    /// At rest at `q` (motors deflected by `K_J^-1 tau_J` are set by [`Simulator::settle_at`]).
    pub fn at_rest(q: JointVector<N>) -> Self {
        SimState {
            q,
            qd: JointVector::zeros(),
            theta: q,
            theta_dot: JointVector::zeros(),
        }
    }

    fn axpy(&self, h: f64, d: &Derivative<N>) -> Self {
        SimState {
            q: self.q + d.q * h,
            qd: self.qd + d.qd * h,
            theta: self.theta + d.theta * h,
            theta_dot: self.theta_dot + d.theta_dot * h,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Derivative<const N: usize> {
    q: JointVector<N>,
    qd: JointVector<N>,
    theta: JointVector<N>,
    theta_dot: JointVector<N>,
}

/// External joint torques acting on the robot during a step: `tau_ext(t, state)`.
pub trait ExternalTorque<const N: usize> {
    /// `tau_ext` at time `t` and state `x` (called at every RK4 stage).
    fn tau_ext(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        t: f64,
        x: &SimState<N>,
    ) -> JointVector<N>;
}

impl<const N: usize, F> ExternalTorque<N> for F
where
    F: FnMut(&Model<N>, &mut Workspace<N>, f64, &SimState<N>) -> JointVector<N>,
{
    fn tau_ext(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        t: f64,
        x: &SimState<N>,
    ) -> JointVector<N> {
        self(model, ws, t, x)
    }
}

/// No external load.
pub fn no_load<const N: usize>(
    _: &Model<N>,
    _: &mut Workspace<N>,
    _: f64,
    _: &SimState<N>,
) -> JointVector<N> {
    JointVector::zeros()
}

/// `M(q)` at `at` for the friction impulse.
#[derive(Clone, Debug)]
struct FrictionInertia<const N: usize> {
    at: JointVector<N>,
    m: SMatrix<f64, N, N>,
}

/// A simulated robot: the true model, its joint parameters and the state.
#[derive(Clone, Debug)]
pub struct Simulator<const N: usize> {
    /// The true dynamics model (the friction impulse caches `M(q)` of it: build a new
    /// simulator for another model).
    pub model: Model<N>,
    /// Joint parameters.
    pub params: JointParams<N>,
    /// Current state. Written directly, the next step still carries the last step's friction
    /// torques (corrected to first order); [`Simulator::set_state`] forgets them.
    pub state: SimState<N>,
    /// Current time \[s\].
    pub t: f64,
    flexible: bool,
    ws: Workspace<N>,
    /// Links that ended the last step stuck by friction.
    stuck: [bool; N],
    /// `M(q)` for the friction impulse and the `q` it was computed at.
    /// with its Cholesky factor (unused slots padded with 1 on the diagonal), if positive definite.
    friction_inertia: Option<FrictionInertia<N>>,
    /// The joints' spring modes for the stuck-joint rule and the `q` they were computed at.
    joint_modes: Option<(JointVector<N>, [f64; N])>,
    /// The friction torques of the last step (link side `tau_F,q`, motor side
    /// `tau_F,theta`), carried as constant torques into the next step's RK4 stages.
    carried: (JointVector<N>, JointVector<N>),
}

/// How far \[rad\] `q` may move before the inertia of the friction impulse is recomputed: it
/// couples an impulse of `h (F_c + F_s)` per joint, so its relative error stays about
/// `|dM/dq| 1e-3` of that.
pub const FRICTION_INERTIA_TOLERANCE: f64 = 1e-3;

/// How far \[rad\] `q` may move before the joint spring modes of the stuck-joint rule are
/// recomputed (they change by a few % over it; the rule only compares them with `2 / h`).
pub const JOINT_MODE_TOLERANCE: f64 = 0.05;

/// Above this `omega_J h` a stuck joint does not carry its holding torque into the next
/// step (see `apply_friction`): RK4's response to a constant torque on the spring mode,
/// `1 - (omega_J h)^2 / 6`, is then below 1/3, and past `sqrt(6)` the carried hold would grow.
pub const STUCK_CARRY_OMEGA_H: f64 = 2.0;

impl<const N: usize> Simulator<N> {
    /// A robot at rest at `q0`.
    pub fn new(model: Model<N>, params: JointParams<N>, q0: JointVector<N>) -> Self {
        let flexible = params.is_flexible(model.dof());
        Simulator {
            model,
            params,
            state: SimState::at_rest(q0),
            t: 0.0,
            flexible,
            ws: Workspace::new(),
            stuck: [false; N],
            friction_inertia: None,
            joint_modes: None,
            carried: (JointVector::zeros(), JointVector::zeros()),
        }
    }

    /// True for the flexible-joint model.
    pub fn is_flexible(&self) -> bool {
        self.flexible
    }

    /// Workspace for extra computations on the true model.
    pub fn workspace(&mut self) -> &mut Workspace<N> {
        &mut self.ws
    }

    /// Puts the robot at rest at link position `q` with the motors deflected so that the
    /// joint torques hold gravity: `theta = q + K_J^-1 g(q)`.
    pub fn settle_at(&mut self, q: JointVector<N>) {
        self.set_state(SimState::at_rest(q));
        if self.flexible {
            let g = *dynamics::gravity(&self.model, &mut self.ws, &q);
            for i in 0..self.model.dof() {
                self.state.theta[i] = q[i] + g[i] / self.params.stiffness[i];
            }
        }
    }

    /// Replaces the state, and forgets the friction the last step carried (its torques and
    /// stuck links belong to the old state). Prefer it to writing [`Simulator::state`].
    pub fn set_state(&mut self, x: SimState<N>) {
        self.state = x;
        self.carried = (JointVector::zeros(), JointVector::zeros());
        self.stuck = [false; N];
    }

    /// The joint torque `tau_J = K_J (theta - q) + D_J (theta_dot - qd)` ((14), with the joint
    /// damping of (13) and (15)) transmitted to the
    /// links (for a rigid robot: zero; use the motor torque).
    pub fn joint_torque(&self, x: &SimState<N>) -> JointVector<N> {
        let mut tau = JointVector::<N>::zeros();
        if self.flexible {
            for i in 0..self.model.dof() {
                tau[i] = self.params.stiffness[i] * (x.theta[i] - x.q[i])
                    + self.params.damping[i] * (x.theta_dot[i] - x.qd[i]);
            }
        }
        tau
    }

    fn derivative(
        &mut self,
        x: &SimState<N>,
        tau_m: &JointVector<N>,
        tau_ext: &JointVector<N>,
    ) -> (Derivative<N>, JointVector<N>) {
        let n = self.model.dof();
        let mut link_tau = JointVector::<N>::zeros();
        let mut theta_ddot = JointVector::<N>::zeros();
        let tau_j = self.joint_torque(x);
        // Friction enters as the last step's torques, held; `apply_friction` corrects them.
        let (f_q, f_theta) = self.carried;
        for i in 0..n {
            if self.flexible {
                // (13): M qdd + n = tau_J + tau_ext - tau_F,q ; (15): B thetadd = tau_m - tau_J - tau_F,theta
                link_tau[i] = tau_j[i] + tau_ext[i] - f_q[i];
                theta_ddot[i] = (tau_m[i] - tau_j[i] - f_theta[i]) / self.params.motor_inertia[i];
            } else {
                // (5): M qdd + n + tau_F = tau_m + tau_ext
                link_tau[i] = tau_m[i] + tau_ext[i] - f_q[i];
            }
        }
        let qdd = *dynamics::aba(&self.model, &mut self.ws, &x.q, &x.qd, &link_tau);
        let d = if self.flexible {
            Derivative {
                q: x.qd,
                qd: qdd,
                theta: x.theta_dot,
                theta_dot: theta_ddot,
            }
        } else {
            Derivative {
                q: x.qd,
                qd: qdd,
                theta: x.qd,
                theta_dot: qdd,
            }
        };
        (d, qdd)
    }

    /// Advances by `dt` with the motor torque `tau_m` held (zero-order hold) and the external
    /// torque `load` evaluated at every RK4 stage. Friction acts as a constant torque over the
    /// step, solved implicitly (backward Euler, [`crate::friction::implicit_impulse`]): the
    /// RK4 stages carry the last step's friction torques, and an impulse at the end corrects
    /// them to this step's. Returns the link acceleration at the start (with the step's
    /// friction as a constant torque).
    pub fn step(
        &mut self,
        dt: f64,
        tau_m: &JointVector<N>,
        load: &mut impl ExternalTorque<N>,
    ) -> JointVector<N> {
        let x0 = self.state;
        let t0 = self.t;
        let e1 = load.tau_ext(&self.model, &mut self.ws, t0, &x0);
        let (k1, qdd0) = self.derivative(&x0, tau_m, &e1);
        let x1 = x0.axpy(0.5 * dt, &k1);
        let e2 = load.tau_ext(&self.model, &mut self.ws, t0 + 0.5 * dt, &x1);
        let (k2, _) = self.derivative(&x1, tau_m, &e2);
        let x2 = x0.axpy(0.5 * dt, &k2);
        let e3 = load.tau_ext(&self.model, &mut self.ws, t0 + 0.5 * dt, &x2);
        let (k3, _) = self.derivative(&x2, tau_m, &e3);
        let x3 = x0.axpy(dt, &k3);
        let e4 = load.tau_ext(&self.model, &mut self.ws, t0 + dt, &x3);
        let (k4, _) = self.derivative(&x3, tau_m, &e4);
        let n = self.model.dof();
        let mut x = x0;
        for i in 0..n {
            x.q[i] += dt / 6.0 * (k1.q[i] + 2.0 * k2.q[i] + 2.0 * k3.q[i] + k4.q[i]);
            x.qd[i] += dt / 6.0 * (k1.qd[i] + 2.0 * k2.qd[i] + 2.0 * k3.qd[i] + k4.qd[i]);
            x.theta[i] +=
                dt / 6.0 * (k1.theta[i] + 2.0 * k2.theta[i] + 2.0 * k3.theta[i] + k4.theta[i]);
            x.theta_dot[i] += dt / 6.0
                * (k1.theta_dot[i]
                    + 2.0 * k2.theta_dot[i]
                    + 2.0 * k3.theta_dot[i]
                    + k4.theta_dot[i]);
        }
        let friction_qdd = self.apply_friction(&x0, &mut x, dt);
        self.state = x;
        self.t = t0 + dt;
        qdd0 + friction_qdd
    }

    /// The friction of one step of length `h`, taken as constant over the step and solved
    /// implicitly (backward Euler). Motor side, per joint: `B (theta_dot - theta_dot*) =
    /// -lambda`. Link side, coupled through the inertia: `M(q0) (qd - qd*) = -lambda` with, per
    /// joint, either sticking (`qd_i = 0`, `|lambda_i| <= h (F_c + F_s)`) or sliding
    /// (`lambda_i = h tau_F(qd_i)`, the Stribeck excess taken at `qd*_i`), found by
    /// [`Simulator::link_friction_velocity`]. Here `qd*` is the velocity without friction:
    /// the RK4 step already applied the carried torques, so their impulse is added back
    /// first (as the momentum `M qd* = M qd + h tau_carried`), and only the difference
    /// `lambda - h tau_carried` acts as an impulse. (Applying the
    /// whole friction as an impulse after the stages is only first order in the step: on a
    /// light wrist link whose spring mode the step resolves at `omega_J h = 2`, the sampled
    /// joint torque then carried 0.38 of a 0.5 N m sliding friction; carried, it carries all
    /// of it.) Positions move by `h/2` times the correction's velocity change (a constant
    /// torque over the step), and a link at rest that ends the step stuck keeps its position
    /// (exact for sticking; the half-step rule is exact only for a constant acceleration, and
    /// would let a stuck light link creep). The lambdas are carried into the next step, but
    /// for stuck joints whose spring mode the step does not resolve (below).
    /// Returns the link acceleration the correction caused.
    fn apply_friction(&mut self, x0: &SimState<N>, x: &mut SimState<N>, h: f64) -> JointVector<N> {
        let n = self.model.dof();
        let (carried_q, carried_theta) = self.carried;
        // The joints' spring modes, for stuck joints only (computed at most once per M).
        let mut omega: Option<[f64; N]> = None;
        if self.flexible {
            for i in 0..n {
                let f = self.params.motor_friction[i];
                let w = 1.0 / self.params.motor_inertia[i];
                let v_free = x.theta_dot[i] + w * h * carried_theta[i];
                let (hold, l) = if f.is_zero() {
                    (0.0, 0.0)
                } else {
                    (f.hold(), implicit_impulse(v_free, w, h, &f))
                };
                let correction = l - h * carried_theta[i];
                x.theta_dot[i] -= w * correction;
                x.theta[i] -= 0.5 * h * w * correction;
                // As on the link side: a stuck motor carries its hold only while its joint's
                // mode is resolved (omega_J h <= 2).
                let stuck = hold > 0.0 && v_free.abs() <= w * h * hold;
                let fast = stuck && {
                    let o = *omega.get_or_insert_with(|| self.joint_modes(&x0.q));
                    o[i] * h > STUCK_CARRY_OMEGA_H
                };
                self.carried.1[i] = if fast { 0.0 } else { l / h };
            }
        }
        let laws: [[FrictionModel; 2]; N] = core::array::from_fn(|i| {
            // The laws acting on the link velocity: tau_F,q, plus the motor's for a rigid joint.
            let motor = if self.flexible || i >= n {
                FrictionModel::default()
            } else {
                self.params.motor_friction[i]
            };
            let link = if i < n {
                self.params.link_friction[i]
            } else {
                FrictionModel::default()
            };
            [link, motor]
        });
        let carried_any = carried_q.iter().any(|c| *c != 0.0);
        if laws.iter().all(|[a, b]| a.is_zero() && b.is_zero()) && !carried_any {
            self.stuck = [false; N];
            return JointVector::zeros();
        }
        let m = self.friction_inertia(&x0.q);
        let v_after = x.qd;
        // The momentum without this step's friction: add back the impulse the carried torques
        // took, p* = M v_after + h tau_carried (exact, no solve). The velocity v* itself only
        // sets the Stribeck level and the first guess of the signs and stuck joints, so its
        // diagonal estimate v_after + h tau_carried / M_ii serves (the active set settles the
        // signs from p*).
        let impulse = carried_q * h;
        let p_star = m * v_after + impulse;
        let v_star = JointVector::<N>::from_fn(|i, _| {
            let mii = m[(i, i)];
            if mii > 0.0 {
                v_after[i] + impulse[i] / mii
            } else {
                v_after[i]
            }
        });
        let Some((v, stuck)) = self.link_friction_velocity(&x0.q, &v_star, &p_star, &laws, h)
        else {
            self.carried.0 = JointVector::zeros();
            return JointVector::zeros();
        };
        let dv = v_after - v;
        x.qd = v;
        x.q -= dv * (0.5 * h);
        // A link at rest at the start that ends stuck has not moved.
        for (i, &now) in stuck.iter().enumerate() {
            if now && x0.qd[i] == 0.0 {
                x.q[i] = x0.q[i];
            }
        }
        self.stuck = stuck;
        // lambda = p* - M v, carried as the torque lambda / h. A sliding joint carries its
        // law's torque. A stuck joint's holding torque is whatever stops the link; carried, it
        // is fed back on itself through the stages of its spring mode, by 1 - alpha per step
        // with alpha = 1 - (omega_J h)^2 / 6 RK4's response to a constant torque there: that
        // settles while omega_J h <= 2 (the default step), but would grow past sqrt(6). Beyond
        // 2 a stuck joint carries nothing, and the impulse alone holds it exactly. Joints
        // without friction carry exactly zero.
        self.carried.0 = (p_star - m * v) / h;
        for i in 0..N {
            let frictionless = i >= n || (laws[i][0].is_zero() && laws[i][1].is_zero());
            let fast = stuck[i] && !frictionless && {
                let o = *omega.get_or_insert_with(|| self.joint_modes(&x0.q));
                o[i] * h > STUCK_CARRY_OMEGA_H
            };
            if frictionless || fast {
                self.carried.0[i] = 0.0;
            }
        }
        -dv / h
    }

    /// The link velocities after the friction impulse: solves `M (v - v*) = -lambda` with
    /// each joint either stuck (`v_i = 0`) or sliding (`lambda_i = h (level_i sgn(v_i) +
    /// F_v,i v_i)`) by an active-set iteration, starting from the last step's stuck joints.
    /// A sliding joint whose velocity would change sign sticks; a stuck joint whose holding
    /// impulse exceeds `h (F_c + F_s)` slides in the direction of that impulse. `None` if `M`
    /// is not positive definite.
    fn link_friction_velocity(
        &mut self,
        q: &JointVector<N>,
        v_star: &JointVector<N>,
        p_star: &JointVector<N>,
        laws: &[[FrictionModel; 2]; N],
        h: f64,
    ) -> Option<(JointVector<N>, [bool; N])> {
        let n = self.model.dof();
        let m = self.friction_inertia(q);
        let p_star = *p_star;
        let active: [bool; N] =
            core::array::from_fn(|i| i < n && !(laws[i][0].is_zero() && laws[i][1].is_zero()));
        // Per joint: sliding level (Stribeck at v*), holding level (at rest), viscous.
        let slide: [f64; N] =
            core::array::from_fn(|i| laws[i][0].level(v_star[i]) + laws[i][1].level(v_star[i]));
        let hold: [f64; N] =
            core::array::from_fn(|i| laws[i][0].level(0.0) + laws[i][1].level(0.0));
        let viscous: [f64; N] = core::array::from_fn(|i| laws[i][0].viscous + laws[i][1].viscous);
        let mut stuck: [bool; N] =
            core::array::from_fn(|i| active[i] && (self.stuck[i] || v_star[i] == 0.0));
        let mut sign: [f64; N] = core::array::from_fn(|i| v_star[i].signum());
        let mut v = JointVector::<N>::zeros();
        // Each pass moves at least one joint between the sets; 4 n + 4 bounds a cycling case.
        for _ in 0..4 * n + 4 {
            // The sliding and free joints L: (M_LL + h diag(F_v)) v_L = p*_L - h level_L sgn_L.
            let mut idx = [0usize; N];
            let mut k = 0;
            for (i, _) in stuck.iter().enumerate().take(n).filter(|(_, s)| !**s) {
                idx[k] = i;
                k += 1;
            }
            let mut a = SMatrix::<f64, N, N>::zeros();
            let mut b = JointVector::<N>::zeros();
            for r in 0..k {
                let i = idx[r];
                for c in 0..k {
                    a[(r, c)] = m[(i, idx[c])];
                }
                if active[i] {
                    a[(r, r)] += h * viscous[i];
                    b[r] = p_star[i] - h * slide[i] * sign[i];
                } else {
                    b[r] = p_star[i];
                }
            }
            if !linalg::cholesky(&mut a, k) {
                return None;
            }
            linalg::cholesky_solve(&a, k, &mut b);
            v = JointVector::zeros();
            for r in 0..k {
                v[idx[r]] = b[r];
            }
            // Sliding joints that would reverse stick.
            let mut changed = false;
            for i in 0..n {
                if active[i] && !stuck[i] && v[i] * sign[i] <= 0.0 {
                    stuck[i] = true;
                    changed = true;
                }
            }
            if changed {
                continue;
            }
            // Stuck joints whose holding impulse lambda = p* - M v exceeds what stiction holds.
            let lambda = p_star - m * v;
            for i in 0..n {
                if stuck[i] && lambda[i].abs() > h * hold[i] {
                    stuck[i] = false;
                    sign[i] = lambda[i].signum();
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        Some((v, stuck))
    }

    /// `M(q)` as last computed within [`FRICTION_INERTIA_TOLERANCE`] of `q`, else anew.
    fn friction_inertia(&mut self, q: &JointVector<N>) -> SMatrix<f64, N, N> {
        self.friction_inertia_cached(q).m
    }

    /// The cache entry for `q` (recomputed beyond [`FRICTION_INERTIA_TOLERANCE`]).
    fn friction_inertia_cached(&mut self, q: &JointVector<N>) -> &FrictionInertia<N> {
        let fresh = match &self.friction_inertia {
            Some(c) => (q - c.at).amax() <= FRICTION_INERTIA_TOLERANCE,
            None => false,
        };
        if !fresh {
            self.friction_inertia = None;
        }
        self.friction_inertia
            .get_or_insert_with(|| FrictionInertia {
                at: *q,
                m: *dynamics::crba(&self.model, &mut self.ws, q),
            })
    }

    /// Per flexible joint, its spring mode `omega_J = sqrt(K_J (1/B + (M^-1)_ii))` [rad/s]
    /// (0 for rigid joints and when `M` has no factor) near `q`: kept while `q` moves less
    /// than [`JOINT_MODE_TOLERANCE`], since only `omega_J h > 2` is asked of it.
    fn joint_modes(&mut self, q: &JointVector<N>) -> [f64; N] {
        if let Some((at, o)) = &self.joint_modes {
            if (q - at).amax() <= JOINT_MODE_TOLERANCE {
                return *o;
            }
        }
        let n = self.model.dof();
        let (flexible, k, b) = (
            self.flexible,
            self.params.stiffness,
            self.params.motor_inertia,
        );
        // M with its unused slots padded (1 on the diagonal), factored.
        let mut padded = self.friction_inertia(q);
        for i in n..N {
            padded[(i, i)] = 1.0;
        }
        let mut omega = [0.0; N];
        if let (true, Some(c)) = (flexible, padded.cholesky()) {
            for (i, w) in omega.iter_mut().enumerate().take(n) {
                if k[i] > 0.0 && b[i] > 0.0 {
                    let mut e = JointVector::<N>::zeros();
                    e[i] = 1.0;
                    let minv_ii = c.solve(&e)[i];
                    *w = (k[i] * (1.0 / b[i] + minv_ii)).sqrt();
                }
            }
        }
        self.joint_modes = Some((*q, omega));
        omega
    }

    /// Mechanical energy of the robot: link kinetic + gravity potential, plus motor kinetic
    /// and elastic energy for flexible joints (18).
    pub fn energy(&mut self) -> f64 {
        let x = self.state;
        let mut e = dynamics::kinetic_energy(&self.model, &mut self.ws, &x.q, &x.qd)
            + dynamics::potential_energy(&self.model, &mut self.ws, &x.q);
        if self.flexible {
            for i in 0..self.model.dof() {
                let d = x.theta[i] - x.q[i];
                e += 0.5 * self.params.motor_inertia[i] * x.theta_dot[i].powi(2)
                    + 0.5 * self.params.stiffness[i] * d * d;
            }
        }
        e
    }
}

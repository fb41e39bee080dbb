//! Controllers of the simulated robot: PD with gravity compensation, computed torque,
//! joint impedance and Cartesian impedance (Fig. 13). For flexible joints the joint-space
//! controllers act on the motor side: PD + gravity with the usual gravity-compensated motor
//! reference `theta_d = q_d + K_J^-1 g(q_d)`, the joint impedance with the reduced model's
//! `theta_d = q_d + K_J^-1 NE(q_d, qd_d, qdd_d)`.

use collisense_core::spatial::{Mat3, Vec3};
use collisense_core::{JointVector, Model, Workspace, dynamics};

use crate::robot::SimState;

/// Desired `(q_d, qd_d, qdd_d)`.
pub type Desired<const N: usize> = (JointVector<N>, JointVector<N>, JointVector<N>);

/// A control law `tau_m = u(t, measured state, desired)`.
pub trait Controller<const N: usize> {
    /// The motor torque command.
    fn torque(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        t: f64,
        x: &SimState<N>,
        desired: &Desired<N>,
    ) -> JointVector<N>;
}

/// Fixed-point iterations for [`gravity_corrected_motor_position`]: each shrinks the error by
/// `|dg/dq| / K_J`, below 1e-2 for a joint-torque-sensing arm, so 4 reach 1e-8 of `K_J^-1 g`.
const MOTOR_POSITION_ITERATIONS: usize = 4;

/// The gravity-corrected motor position `q_bar = theta - K_J^-1 g(q_bar)` (Ott,
/// Albu-Schaeffer), equal to the link position `q` at rest: the static joint deflection
/// removed from `theta`, by a fixed number of fixed-point steps from `q_bar = theta`.
fn gravity_corrected_motor_position<const N: usize>(
    model: &Model<N>,
    ws: &mut Workspace<N>,
    stiffness: &JointVector<N>,
    theta: &JointVector<N>,
) -> JointVector<N> {
    let mut q_bar = *theta;
    for _ in 0..MOTOR_POSITION_ITERATIONS {
        let g = *dynamics::gravity(model, ws, &q_bar);
        for i in 0..model.dof() {
            q_bar[i] = theta[i] - g[i] / stiffness[i];
        }
    }
    q_bar
}

/// The joint torque feedback `(s, D_s)` of the DLR/KUKA LWR's joint controller on joint `i`:
/// a law's output `u` becomes `s u + (1 - s) tau_J - D_s tau_J_dot`, with `tau_J` and its
/// rate from the motor and link measurements (14).
fn torque_feedback<const N: usize>(
    u: f64,
    i: usize,
    stiffness: &JointVector<N>,
    x: &SimState<N>,
    (s, ds): (f64, f64),
) -> f64 {
    let tau_j = stiffness[i] * (x.theta[i] - x.q[i]);
    let tau_j_dot = stiffness[i] * (x.theta_dot[i] - x.qd[i]);
    s * u + (1.0 - s) * tau_j - ds * tau_j_dot
}

/// Motor reference and gravity feedforward for a flexible-joint robot.
fn motor_reference<const N: usize>(
    model: &Model<N>,
    ws: &mut Workspace<N>,
    stiffness: &JointVector<N>,
    qd: &JointVector<N>,
) -> (JointVector<N>, JointVector<N>) {
    let g = *dynamics::gravity(model, ws, qd);
    let mut theta = *qd;
    for i in 0..model.dof() {
        theta[i] += g[i] / stiffness[i];
    }
    (theta, g)
}

/// PD with gravity compensation: rigid `tau = Kp (q_d - q) + Kd (qd_d - qd) + g(q)`; flexible
/// `tau_m = Kp (theta_d - theta) + Kd (qd_d - theta_dot) + g(q_d)`.
#[derive(Clone, Debug)]
pub struct PdGravity<const N: usize> {
    /// Proportional gains [N m/rad].
    pub kp: JointVector<N>,
    /// Derivative gains [N m s/rad].
    pub kd: JointVector<N>,
    /// `Some(K_J)` for a flexible-joint robot (motor-side control).
    pub flexible: Option<JointVector<N>>,
    /// Flexible joints: joint torque feedback `(s, D_s)` of the full-state-feedback joint
    /// controller of the DLR/KUKA LWR (Albu-Schaeffer and Ott): the PD output `u` becomes
    /// `tau_m = s u + (1 - s) tau_J - D_s tau_J_dot`, which scales the apparent motor inertia
    /// down by `s` and damps the joint vibrations. `(1, 0)`: no torque feedback.
    pub torque_feedback: (f64, f64),
}

impl<const N: usize> Controller<N> for PdGravity<N> {
    fn torque(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        _t: f64,
        x: &SimState<N>,
        d: &Desired<N>,
    ) -> JointVector<N> {
        let n = model.dof();
        let mut tau = JointVector::<N>::zeros();
        match &self.flexible {
            Some(k) => {
                let (theta_d, g) = motor_reference(model, ws, k, &d.0);
                for i in 0..n {
                    let u = self.kp[i] * (theta_d[i] - x.theta[i])
                        + self.kd[i] * (d.1[i] - x.theta_dot[i])
                        + g[i];
                    tau[i] = torque_feedback(u, i, k, x, self.torque_feedback);
                }
            }
            None => {
                let g = *dynamics::gravity(model, ws, &x.q);
                for i in 0..n {
                    tau[i] =
                        self.kp[i] * (d.0[i] - x.q[i]) + self.kd[i] * (d.1[i] - x.qd[i]) + g[i];
                }
            }
        }
        tau
    }
}

/// Joint impedance with dynamics feedforward: rigid `tau = K (q_d - q) + D (qd_d - qd) + g(q) +
/// [NE(q_d, qd_d, qdd_d) - g(q_d)]`. Flexible joints, on the motor side: the link needs
/// `tau_J,d = NE(q_d, qd_d, qdd_d)` (13), so the motor is sent to `theta_d = q_d + K_J^-1
/// tau_J,d` (14) with its own inertia's share (15), `u = K (theta_d - theta) + D (qd_d -
/// theta_dot) + tau_J,d + (B / s) qdd_d`, the `1 / s` undoing the torque feedback's scaling of
/// `B` (`theta_dd_d` taken as `qdd_d`: the `K_J^-1 d^2 tau_J,d / dt^2` term is dropped).
#[derive(Clone, Debug)]
pub struct JointImpedance<const N: usize> {
    /// Joint stiffness [N m/rad].
    pub stiffness: JointVector<N>,
    /// Joint damping [N m s/rad].
    pub damping: JointVector<N>,
    /// `Some(K_J)` for a flexible-joint robot.
    pub flexible: Option<JointVector<N>>,
    /// Flexible joints: the motor inertia `B` (link side) of (15), for the feedforward of the
    /// motor's own acceleration. Unused for a rigid robot (its model carries `B` as armature).
    pub motor_inertia: JointVector<N>,
    /// Flexible joints: the joint torque feedback `(s, D_s)` of [`PdGravity`], applied to
    /// the whole law's output (feedforward included). `(1, 0)`: none.
    pub torque_feedback: (f64, f64),
}

impl<const N: usize> Controller<N> for JointImpedance<N> {
    fn torque(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        t: f64,
        x: &SimState<N>,
        d: &Desired<N>,
    ) -> JointVector<N> {
        let Some(k) = &self.flexible else {
            let ff =
                *dynamics::rnea(model, ws, &d.0, &d.1, &d.2) - *dynamics::gravity(model, ws, &d.0);
            let mut pd = PdGravity {
                kp: self.stiffness,
                kd: self.damping,
                flexible: None,
                torque_feedback: (1.0, 0.0),
            };
            return pd.torque(model, ws, t, x, d) + ff;
        };
        let tau_jd = *dynamics::rnea(model, ws, &d.0, &d.1, &d.2);
        // s >= 1 in a scenario; a law built by hand with s <= 0 (which would drop u) is taken
        // as no feedback at all.
        let feedback = if self.torque_feedback.0 > 0.0 {
            self.torque_feedback
        } else {
            (1.0, 0.0)
        };
        let s = feedback.0;
        let mut tau = JointVector::<N>::zeros();
        for i in 0..model.dof() {
            let theta_d = d.0[i] + tau_jd[i] / k[i];
            let u = self.stiffness[i] * (theta_d - x.theta[i])
                + self.damping[i] * (d.1[i] - x.theta_dot[i])
                + tau_jd[i]
                + self.motor_inertia[i] / s * d.2[i];
            tau[i] = torque_feedback(u, i, k, x, feedback);
        }
        tau
    }
}

/// Computed torque (rigid): `tau = M(q) (qdd_d + Kd (qd_d - qd) + Kp (q_d - q)) + C qd + g`.
#[derive(Clone, Debug)]
pub struct ComputedTorque<const N: usize> {
    /// Proportional gains [1/s^2].
    pub kp: JointVector<N>,
    /// Derivative gains [1/s].
    pub kd: JointVector<N>,
}

impl<const N: usize> Controller<N> for ComputedTorque<N> {
    fn torque(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        _t: f64,
        x: &SimState<N>,
        d: &Desired<N>,
    ) -> JointVector<N> {
        let mut a = d.2;
        for i in 0..model.dof() {
            a[i] += self.kd[i] * (d.1[i] - x.qd[i]) + self.kp[i] * (d.0[i] - x.q[i]);
        }
        *dynamics::rnea(model, ws, &x.q, &x.qd, &a)
    }
}

/// Cartesian impedance at a point of a body (Fig. 13): `tau = J^T (K_x (x_d - x) + D_x (xd_d - xd);
/// K_r e_R - D_r w) - D_null qd + g(q)`, the translational target from `target(t) = (x_d, xd_d)`
/// and the orientation held at `rotation`. For flexible joints the law acts on the motor side
/// (Albu-Schaeffer and Ott): `q` and `qd` are replaced by the gravity-corrected motor position
/// `q_bar = theta - K_J^-1 g(q_bar)` and `theta_dot`, which keeps the loop passive.
pub struct CartesianImpedance<const N: usize> {
    /// Body that carries the controlled point.
    pub body: usize,
    /// Point in the body frame.
    pub point: Vec3,
    /// Translational stiffness [N/m] per world axis.
    pub stiffness: Vec3,
    /// Translational damping [N s/m].
    pub damping: Vec3,
    /// Rotational stiffness [N m/rad] and damping [N m s/rad].
    pub rotational: (f64, f64),
    /// Desired orientation of the body (world).
    pub rotation: Mat3,
    /// Joint damping `-D qd` on every joint [N m s/rad] (not projected into the null space:
    /// it damps the Cartesian motion too).
    pub null_damping: f64,
    /// Desired position and velocity of the point at time t (world).
    pub target: Box<dyn Fn(f64) -> (Vec3, Vec3) + Send>,
    /// `Some(K_J)` for a flexible-joint robot.
    pub flexible: Option<JointVector<N>>,
    /// Flexible joints: the joint torque feedback `(s, D_s)` of [`PdGravity`], applied to
    /// the law's output `u`: `tau_m = s u + (1 - s) tau_J - D_s tau_J_dot`. `(1, 0)`: none.
    pub torque_feedback: (f64, f64),
}

impl<const N: usize> Controller<N> for CartesianImpedance<N> {
    fn torque(
        &mut self,
        model: &Model<N>,
        ws: &mut Workspace<N>,
        t: f64,
        x: &SimState<N>,
        _d: &Desired<N>,
    ) -> JointVector<N> {
        let n = model.dof();
        let (q, qd) = match &self.flexible {
            Some(k) => (
                gravity_corrected_motor_position(model, ws, k, &x.theta),
                x.theta_dot,
            ),
            None => (x.q, x.qd),
        };
        let Ok(j) = dynamics::jacobian(model, ws, &q, self.body, &self.point) else {
            return JointVector::zeros();
        };
        let j = *j;
        let pose = ws.body_poses()[self.body];
        let pos = pose.act_point(&self.point);
        let twist = j * qd;
        let v = Vec3::new(twist[0], twist[1], twist[2]);
        let w = Vec3::new(twist[3], twist[4], twist[5]);
        let (xd, vd) = (self.target)(t);
        let f = (xd - pos).component_mul(&self.stiffness) + (vd - v).component_mul(&self.damping);
        // Orientation error e_R = 1/2 vee(R_d R^T - R R_d^T)
        let e = self.rotation * pose.rot.transpose();
        let er = Vec3::new(
            e[(2, 1)] - e[(1, 2)],
            e[(0, 2)] - e[(2, 0)],
            e[(1, 0)] - e[(0, 1)],
        ) * 0.5;
        let m = er * self.rotational.0 - w * self.rotational.1;
        let g = *dynamics::gravity(model, ws, &q);
        let mut tau = JointVector::<N>::zeros();
        for c in 0..n {
            let mut s = g[c] - self.null_damping * qd[c];
            for r in 0..3 {
                s += j[(r, c)] * f[r] + j[(r + 3, c)] * m[r];
            }
            tau[c] = s;
        }
        if let Some(k) = &self.flexible {
            for i in 0..n {
                tau[i] = torque_feedback(tau[i], i, k, x, self.torque_feedback);
            }
        }
        tau
    }
}

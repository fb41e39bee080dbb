//! Sensor nonidealities of the survey's Sec. VII-B, each switchable alone (Fig. 8) or all at
//! once, seeded: what the monitors see instead of the true state.

use collisense_core::spatial::sin_cos_slice;
use collisense_core::{JointState, JointVector};
use collisense_model::Sensors;

use crate::robot::SimState;

/// Which of the Sec. VII-B effects are on. Physical effects (link friction) and model errors
/// (end-effector mass) are applied by the scenario runner; the rest here. A rigid robot has
/// no joint torque sensor: the runner reports its `tau_J` as the commanded `tau_m`, so the
/// tau_J effects (2, 3 and the tau_J delay) do not act there; its link position is the motor
/// encoder's (`q = theta`), so the theta effects (1 and the theta delay) act on `q`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Effects {
    /// 1) Motor encoder quantisation (`motor_encoder_increments` per motor revolution).
    pub encoder_quantization: bool,
    /// 1) First-order filter on theta (`position_filter_hz`).
    pub position_filter: bool,
    /// 2) Uniform tau_J noise (+- `joint_torque_noise`).
    pub torque_noise: bool,
    /// 2) tau_J hysteresis (`joint_torque_hysteresis` wide).
    pub torque_hysteresis: bool,
    /// 2) tau_J quantisation (`joint_torque_bits` over +- the sensor range).
    pub torque_quantization: bool,
    /// 2) First-order filter on tau_J (`joint_torque_filter_hz`).
    pub torque_filter: bool,
    /// 3) Harmonic-drive ripple on the measured tau_J at twice the motor speed.
    pub harmonic_drive_ripple: bool,
    /// 4) Link position estimated as `q^ = theta - K_J^-1 tau_J` (25) instead of measured.
    pub link_position_estimate: bool,
    /// 5) Link velocity by numerical differentiation with a first-order filter (`velocity_filter_hz`).
    pub velocity_differentiation: bool,
    /// 6) Link-side Coulomb friction (physical, applied by the runner).
    pub link_friction: bool,
    /// 7) The monitors' model carries only 50 % of the end-effector mass (applied by the runner).
    pub payload_model_error: bool,
    /// 8) Delay of theta (`position_delay`).
    pub position_delay: bool,
    /// 8) Delay of tau_J (`joint_torque_delay`).
    pub torque_delay: bool,
    /// Beyond the survey's list: uniform noise on the measured motor torque (+-
    /// `motor_torque_noise`, zero in the LWR profile).
    pub motor_torque_noise: bool,
}

impl Effects {
    /// Every effect on.
    pub fn all() -> Self {
        Effects {
            encoder_quantization: true,
            position_filter: true,
            torque_noise: true,
            torque_hysteresis: true,
            torque_quantization: true,
            torque_filter: true,
            harmonic_drive_ripple: true,
            link_position_estimate: true,
            velocity_differentiation: true,
            link_friction: true,
            payload_model_error: true,
            position_delay: true,
            torque_delay: true,
            motor_torque_noise: true,
        }
    }

    /// The names of the effects, in the survey's order (for Fig. 8 tables).
    pub const NAMES: [&'static str; 13] = [
        "encoder_quantization",
        "position_filter",
        "torque_noise",
        "torque_hysteresis",
        "torque_quantization",
        "torque_filter",
        "harmonic_drive_ripple",
        "link_position_estimate",
        "velocity_differentiation",
        "link_friction",
        "payload_model_error",
        "position_delay",
        "torque_delay",
    ];

    /// The effects beyond the survey's list (not in the Fig. 8 table).
    pub const EXTRA_NAMES: [&'static str; 1] = ["motor_torque_noise"];

    /// Only the effect named `name` (one of [`Effects::NAMES`] or [`Effects::EXTRA_NAMES`]).
    pub fn only(name: &str) -> Option<Self> {
        let mut e = Effects::default();
        e.set(name, true).then_some(e)
    }

    /// Switches the effect `name`; false if there is none of that name.
    pub fn set(&mut self, name: &str, on: bool) -> bool {
        let f = match name {
            "encoder_quantization" => &mut self.encoder_quantization,
            "position_filter" => &mut self.position_filter,
            "torque_noise" => &mut self.torque_noise,
            "torque_hysteresis" => &mut self.torque_hysteresis,
            "torque_quantization" => &mut self.torque_quantization,
            "torque_filter" => &mut self.torque_filter,
            "harmonic_drive_ripple" => &mut self.harmonic_drive_ripple,
            "link_position_estimate" => &mut self.link_position_estimate,
            "velocity_differentiation" => &mut self.velocity_differentiation,
            "link_friction" => &mut self.link_friction,
            "payload_model_error" => &mut self.payload_model_error,
            "position_delay" => &mut self.position_delay,
            "torque_delay" => &mut self.torque_delay,
            "motor_torque_noise" => &mut self.motor_torque_noise,
            "delays" => {
                self.position_delay = on;
                self.torque_delay = on;
                return true;
            }
            _ => return false,
        };
        *f = on;
        true
    }

    /// True if no effect is on.
    pub fn is_ideal(&self) -> bool {
        *self == Effects::default()
    }

    /// Why the effect `name` would change nothing on a robot with sensor specs `spec`, if it
    /// would not: a parameter of zero, a rigid robot's missing torque sensor, a delay shorter
    /// than half the sample period `dt`. `torque_range` is each joint's tau_J full scale.
    /// `None` for an effect that acts (and for an unknown name).
    pub fn inert(
        name: &str,
        spec: &Sensors,
        flexible: bool,
        torque_range: &[f64],
        dt: f64,
    ) -> Option<String> {
        let zero = |key: &str| Some(format!("the profile's `[sensors] {key}` is 0"));
        let torque_sensor = matches!(
            name,
            "torque_noise"
                | "torque_hysteresis"
                | "torque_quantization"
                | "torque_filter"
                | "harmonic_drive_ripple"
                | "torque_delay"
                | "link_position_estimate"
        );
        if torque_sensor && !flexible {
            return Some("a rigid robot has no joint torque sensor (tau_J is tau_m)".into());
        }
        let short = |key: &str, d: f64| {
            ((d / dt).round() < 1.0).then(|| {
                format!("the profile's `[sensors] {key}` ({d} s) rounds to no sample of {dt} s")
            })
        };
        match name {
            "encoder_quantization" if spec.motor_encoder_increments == 0 => {
                zero("motor_encoder_increments")
            }
            "position_filter" if spec.position_filter_hz <= 0.0 => zero("position_filter_hz"),
            "torque_noise" if spec.joint_torque_noise <= 0.0 => zero("joint_torque_noise"),
            "torque_hysteresis" if spec.joint_torque_hysteresis <= 0.0 => {
                zero("joint_torque_hysteresis")
            }
            "torque_quantization" if spec.joint_torque_bits == 0 => zero("joint_torque_bits"),
            // Joints without a full scale are left unquantised; with none, nothing is.
            "torque_quantization" if torque_range.iter().all(|&r| !(r > 0.0)) => Some(
                "no joint has a tau_J full scale (`torque_sensor_range` or `torque_limit`)".into(),
            ),
            "torque_filter" if spec.joint_torque_filter_hz <= 0.0 => zero("joint_torque_filter_hz"),
            "harmonic_drive_ripple" if spec.harmonic_drive_ripple <= 0.0 => {
                zero("harmonic_drive_ripple")
            }
            "motor_torque_noise" if spec.motor_torque_noise <= 0.0 => zero("motor_torque_noise"),
            "position_delay" => short("position_delay", spec.position_delay),
            "torque_delay" => short("joint_torque_delay", spec.joint_torque_delay),
            // Both delays: inert only if neither acts (a rigid robot's tau_J delay never does).
            "delays" => {
                let theta = short("position_delay", spec.position_delay);
                let tau = if flexible {
                    short("joint_torque_delay", spec.joint_torque_delay)
                } else {
                    Some("a rigid robot has no joint torque sensor".into())
                };
                theta.zip(tau).map(|(a, b)| format!("{a}; {b}"))
            }
            _ => None,
        }
    }
}

/// A small seeded generator (SplitMix64) for the sensor noise.
#[derive(Clone, Debug)]
struct Noise(u64);

impl Noise {
    fn uniform(&mut self, a: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        let u = (z >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        a * (2.0 * u - 1.0)
    }
}

/// A fixed delay of whole samples.
#[derive(Clone, Debug)]
struct Delay<const N: usize> {
    buffer: Vec<JointVector<N>>,
    head: usize,
    filled: bool,
}

impl<const N: usize> Delay<N> {
    fn new(samples: usize) -> Self {
        Delay {
            buffer: vec![JointVector::zeros(); samples],
            head: 0,
            filled: false,
        }
    }

    /// Pushes `x` and returns the value `samples` ago: the first value pushed until there
    /// is one that old, and `x` itself for a delay of no samples.
    fn push(&mut self, x: JointVector<N>) -> JointVector<N> {
        if self.buffer.is_empty() {
            return x;
        }
        if !self.filled {
            self.buffer.iter_mut().for_each(|b| *b = x);
            self.filled = true;
        }
        let out = self.buffer[self.head];
        self.buffer[self.head] = x;
        self.head = (self.head + 1) % self.buffer.len();
        out
    }
}

/// The measurement chain of one robot, applied at the sensor rate.
///
/// The tau_J chain, in order: the front end (the true torque with the harmonic-drive ripple
/// and the hysteresis) through the 300 Hz filter, advanced at the simulation step
/// ([`SensorChain::advance`]); then, at each sample, the 1 ms delay, the uniform noise and
/// the 12-bit quantisation. The survey lists the four effects without an order. The noise
/// enters after the filter, as noise of the sampling electronics would: nothing smooths it
/// before the monitors, which is the harder case for thresholds (through the filter, a
/// uniform +-0.3 N m drawn at the simulation rate would reach the samples attenuated).
#[derive(Clone, Debug)]
pub struct SensorChain<const N: usize> {
    n: usize,
    effects: Effects,
    spec: Sensors,
    stiffness: JointVector<N>,
    gear: JointVector<N>,
    torque_range: JointVector<N>,
    noise: Noise,
    /// The motor torque's own generator, so that switching it on leaves the tau_J noise as
    /// it was.
    motor_noise: Noise,
    theta_delay: Delay<N>,
    tau_delay: Delay<N>,
    /// The front-end filter states and their last inputs `(y, u)`.
    theta_filt: Option<(JointVector<N>, JointVector<N>)>,
    tau_filt: Option<(JointVector<N>, JointVector<N>)>,
    hysteresis: Option<JointVector<N>>,
    q_prev: Option<(f64, JointVector<N>, JointVector<N>)>,
    qd_filt: JointVector<N>,
    theta_prev: Option<(f64, JointVector<N>)>,
    /// The front-end filters' coefficients (theta, tau_J) for the step `h`.
    front_factors: Option<(f64, FirstOrderHold, FirstOrderHold)>,
}

/// A first-order low pass `T y' = u - y` advanced over a step `h` exactly for an input that
/// is linear across the step (first-order hold): `y_k = a y_(k-1) + (1 - a) u_k + c (u_k -
/// u_(k-1))` with `a = exp(-h / T)` and `c = a - (T / h)(1 - a)`. It lags a ramp by exactly
/// `T`, where taking the input as held at its end value (`c = 0`) lags it by
/// `h / (exp(h / T) - 1)`, 28 % short of `T` for a 300 Hz filter at a 1/3 ms step.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FirstOrderHold {
    a: f64,
    c: f64,
}

impl FirstOrderHold {
    /// No filter: `y = u`.
    const THROUGH: FirstOrderHold = FirstOrderHold { a: 0.0, c: 0.0 };

    fn new(time_constant: f64, h: f64) -> Self {
        let a = (-h / time_constant).exp();
        // (T / h)(1 - a) = -expm1(-x) / x, x = h / T (c itself, about -x/2 for a small x,
        // is the difference of two numbers near 1: an absolute error of an ulp).
        let x = h / time_constant;
        FirstOrderHold {
            a,
            c: a + (-x).exp_m1() / x,
        }
    }

    /// One step to the input `u`; the state `(y, u_prev)` starts at rest on the first input.
    fn step<const N: usize>(
        &self,
        state: &mut Option<(JointVector<N>, JointVector<N>)>,
        u: &JointVector<N>,
    ) {
        let (y, u_prev) = state.get_or_insert((*u, *u));
        *y = *y * self.a + u * (1.0 - self.a) + (u - *u_prev) * self.c;
        *u_prev = *u;
    }
}

impl<const N: usize> SensorChain<N> {
    /// A chain for `n` joints with sensor specs `spec`, joint stiffness (for (25)), gear ratios
    /// (for the encoder and the ripple), torque sensor ranges, the sample period `dt` (for the
    /// delays) and a noise seed.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        n: usize,
        effects: Effects,
        spec: Sensors,
        stiffness: JointVector<N>,
        gear: JointVector<N>,
        torque_range: JointVector<N>,
        dt: f64,
        seed: u64,
    ) -> Self {
        // Whole samples: a delay is a number of bus cycles (1 ms at 1.5 kHz reads 2 samples).
        let samples = |d: f64| (d / dt).round().max(0.0) as usize;
        let (theta_delay, tau_delay) = (
            samples(spec.position_delay),
            samples(spec.joint_torque_delay),
        );
        SensorChain {
            n,
            effects,
            spec,
            stiffness,
            gear,
            torque_range,
            noise: Noise(seed ^ 0x5EED_5EED_5EED_5EED),
            motor_noise: Noise(seed ^ 0x7A0_7A0_7A0_7A0),
            theta_delay: Delay::new(theta_delay),
            tau_delay: Delay::new(tau_delay),
            theta_filt: None,
            tau_filt: None,
            hysteresis: None,
            q_prev: None,
            qd_filt: JointVector::zeros(),
            theta_prev: None,
            front_factors: None,
        }
    }

    /// The effects in use.
    pub fn effects(&self) -> &Effects {
        &self.effects
    }

    /// The motor position the encoder reads, on the link side: `theta` of a flexible joint;
    /// of a rigid one the link position `q` itself (the simulator's rigid `theta` is only a
    /// copy of it that its friction step does not keep).
    fn motor_position(&self, x: &SimState<N>) -> JointVector<N> {
        JointVector::from_fn(|i, _| {
            if self.stiffness[i] > 0.0 {
                x.theta[i]
            } else {
                x.q[i]
            }
        })
    }

    /// The motor velocity on the link side (`qd` for a rigid joint, as [`Self::motor_position`]).
    fn motor_velocity(&self, x: &SimState<N>) -> JointVector<N> {
        JointVector::from_fn(|i, _| {
            if self.stiffness[i] > 0.0 {
                x.theta_dot[i]
            } else {
                x.qd[i]
            }
        })
    }

    fn front_end_inputs(
        &mut self,
        x: &SimState<N>,
        tau_j: &JointVector<N>,
    ) -> (JointVector<N>, JointVector<N>) {
        let n = self.n;
        let e = self.effects;
        let s = self.spec;
        let mut theta = self.motor_position(x);
        if e.encoder_quantization && s.motor_encoder_increments > 0 {
            let quantum = core::f64::consts::TAU / s.motor_encoder_increments as f64;
            for i in 0..n {
                let motor = theta[i] * self.gear[i];
                theta[i] = (motor / quantum).round() * quantum / self.gear[i];
            }
        }
        let mut tau = *tau_j;
        if e.harmonic_drive_ripple {
            let motor = self.motor_position(x);
            let arg: [f64; N] = core::array::from_fn(|i| 2.0 * motor[i] * self.gear[i]);
            let (mut sin, mut cos) = ([0.0; N], [0.0; N]);
            sin_cos_slice(&arg[..n], &mut sin[..n], &mut cos[..n]);
            for i in 0..n {
                tau[i] += s.harmonic_drive_ripple * sin[i];
            }
        }
        if e.torque_hysteresis && s.joint_torque_hysteresis > 0.0 {
            // Play operator: the output moves only when the input leaves a band of the width.
            let h = self.hysteresis.get_or_insert(tau);
            let w = 0.5 * s.joint_torque_hysteresis;
            for i in 0..n {
                h[i] = h[i].clamp(tau[i] - w, tau[i] + w);
                tau[i] = h[i];
            }
        }
        (theta, tau)
    }

    /// The continuous-time front end (encoder quantisation, ripple, hysteresis and the analog
    /// first-order filters on theta and tau_J), advanced by `h` at the simulation rate so the
    /// filters act on the continuous signals, as the sensor electronics do.
    pub fn advance(&mut self, h: f64, x: &SimState<N>, tau_j: &JointVector<N>) {
        if !(h > 0.0 && h.is_finite()) {
            return;
        }
        let (theta, tau) = self.front_end_inputs(x, tau_j);
        let e = self.effects;
        let s = self.spec;
        let filter = |on: bool, hz: f64| {
            if on && hz > 0.0 {
                FirstOrderHold::new(1.0 / (core::f64::consts::TAU * hz), h)
            } else {
                FirstOrderHold::THROUGH
            }
        };
        let (f_theta, f_tau) = match self.front_factors {
            Some((at, a, b)) if at == h => (a, b),
            _ => {
                let a = filter(e.position_filter, s.position_filter_hz);
                let b = filter(e.torque_filter, s.joint_torque_filter_hz);
                self.front_factors = Some((h, a, b));
                (a, b)
            }
        };
        f_theta.step(&mut self.theta_filt, &theta);
        f_tau.step(&mut self.tau_filt, &tau);
    }

    /// The motor torque `tau_m` as measured: with its noise when that effect is on (the
    /// controller's new command, taken after [`SensorChain::measure`] has given the state it
    /// is computed from).
    pub fn motor_torque(&mut self, tau_m: &JointVector<N>) -> JointVector<N> {
        let mut tau_m = *tau_m;
        if self.effects.motor_torque_noise && self.spec.motor_torque_noise > 0.0 {
            for i in 0..self.n {
                tau_m[i] += self.motor_noise.uniform(self.spec.motor_torque_noise);
            }
        }
        tau_m
    }

    /// One sample at time `t`: the true state, the true joint torque and the commanded motor
    /// torque -> what the monitors see. The front end's state comes from [`SensorChain::advance`];
    /// sampling adds the delays, the tau_J noise and the 12-bit quantisation. The motor
    /// torque comes back as given: its noise is [`SensorChain::motor_torque`]'s.
    pub fn measure(
        &mut self,
        t: f64,
        x: &SimState<N>,
        tau_j: &JointVector<N>,
        tau_m: &JointVector<N>,
    ) -> JointState<N> {
        let n = self.n;
        let e = self.effects;
        let s = self.spec;
        let dt_filter = |hz: f64, dt: f64| (-core::f64::consts::TAU * hz * dt).exp();
        // The filter states carry the front end when the filters are on; otherwise the front
        // end is evaluated on the sample itself.
        let (theta_now, tau_now) = self.front_end_inputs(x, tau_j);
        let theta_front = match self.theta_filt {
            Some((f, _)) if e.position_filter && s.position_filter_hz > 0.0 => f,
            _ => theta_now,
        };
        let tau_front = match self.tau_filt {
            Some((f, _)) if e.torque_filter && s.joint_torque_filter_hz > 0.0 => f,
            _ => tau_now,
        };
        let theta = if e.position_delay {
            self.theta_delay.push(theta_front)
        } else {
            theta_front
        };
        let mut tau = if e.torque_delay {
            self.tau_delay.push(tau_front)
        } else {
            tau_front
        };
        for i in 0..n {
            if e.torque_noise {
                tau[i] += self.noise.uniform(s.joint_torque_noise);
            }
            if e.torque_quantization && s.joint_torque_bits > 0 {
                let range = self.torque_range[i];
                if range > 0.0 {
                    // 2^b codes over +-R: -2^(b-1) ..= 2^(b-1) - 1 steps (reads -R .. R - step).
                    let codes = (1u64 << s.joint_torque_bits) as f64;
                    let quantum = 2.0 * range / codes;
                    let code = (tau[i] / quantum)
                        .round()
                        .clamp(-0.5 * codes, 0.5 * codes - 1.0);
                    tau[i] = code * quantum;
                }
            }
        }
        // Link position: of a flexible joint (25) estimated or measured; of a rigid joint the
        // motor encoder's (through the gear, `q = theta`), with its quantisation, filter and
        // delay.
        let q = JointVector::from_fn(|i, _| {
            if i >= n {
                x.q[i]
            } else if self.stiffness[i] > 0.0 {
                if e.link_position_estimate {
                    theta[i] - tau[i] / self.stiffness[i]
                } else {
                    x.q[i]
                }
            } else {
                theta[i]
            }
        });
        let qd = if e.velocity_differentiation {
            if let Some((tp, qp, _)) = self.q_prev {
                let h = t - tp;
                if h > 0.0 {
                    let a = if s.velocity_filter_hz > 0.0 {
                        dt_filter(s.velocity_filter_hz, h)
                    } else {
                        0.0
                    };
                    for i in 0..n {
                        self.qd_filt[i] = a * self.qd_filt[i] + (1.0 - a) * (q[i] - qp[i]) / h;
                    }
                }
            } else {
                self.qd_filt = x.qd;
            }
            self.qd_filt
        } else {
            x.qd
        };
        // Motor velocity: differentiated from the measured theta when it is nonideal (an
        // effect switched on that acts: increments, a corner frequency, a delay of samples).
        let theta_nonideal = (e.encoder_quantization && s.motor_encoder_increments > 0)
            || (e.position_filter && s.position_filter_hz > 0.0)
            || (e.position_delay && !self.theta_delay.buffer.is_empty());
        let theta_dot = if theta_nonideal {
            match self.theta_prev {
                Some((tp, thp)) if t > tp => (theta - thp) / (t - tp),
                _ => self.motor_velocity(x),
            }
        } else {
            self.motor_velocity(x)
        };
        self.q_prev = Some((t, q, qd));
        self.theta_prev = Some((t, theta));
        JointState {
            t,
            q,
            qd,
            theta,
            theta_dot,
            tau_m: *tau_m,
            tau_j: tau,
            ..Default::default()
        }
    }
}

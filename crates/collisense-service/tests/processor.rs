//! The service's per-sample logic without shared memory: every fault a real system produces
//! (NaN, out-of-range values, a wrong joint count, missing arrays, sequence gaps, duplicates,
//! reordering, restarts, silence) is answered with the right status, and the observer
//! behaves as if the fault had not happened.

use std::path::Path;

use collisense_model::Robot;
use collisense_model::monitors::{Method, MonitorConfig, PerJoint, ThresholdSpec};
use collisense_service::messages::{JointStateMsg, MAX_DOF, fields, status};
use collisense_service::processor::Processor;

fn robot() -> Robot<MAX_DOF> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/robots");
    Robot::from_urdf(root.join("lwr4.urdf"), None).unwrap()
}

fn config(threshold: f64) -> MonitorConfig {
    MonitorConfig {
        name: Some("mo".into()),
        method: Method::MomentumObserver,
        gain: PerJoint::Scalar(50.0),
        torque: "joint".into(),
        integration: "trapezoid".into(),
        thresholds: Some(ThresholdSpec::Values(PerJoint::Scalar(threshold))),
        contact_thresholds: None,
        debounce: 1,
        isolation: true,
        wrench_link: None,
        cutoff_hz: 0.0,
        friction_correction: None,
    }
}

/// A robot at rest holding gravity at q, with an extra torque `push` on joint `j`.
fn sample(r: &Robot<MAX_DOF>, seq: u64, stamp_ns: u64, push: f64, j: usize) -> JointStateMsg {
    let n = r.model.dof();
    let mut m = JointStateMsg {
        seq,
        stamp_ns,
        dof: n as u32,
        fields: fields::Q | fields::QD | fields::TAU_J,
        ..Default::default()
    };
    let q: Vec<f64> = (0..n).map(|i| 0.2 + 0.1 * i as f64).collect();
    let mut ws = collisense_core::Workspace::<MAX_DOF>::new();
    let qv =
        collisense_core::JointVector::<MAX_DOF>::from_fn(|i, _| if i < n { q[i] } else { 0.0 });
    let g = *collisense_core::dynamics::gravity(&r.model, &mut ws, &qv);
    for i in 0..n {
        m.q[i] = q[i];
        // tau = g - tau_ext: an external torque +push on joint j is balanced by the motors
        m.tau_j[i] = g[i] - if i == j { push } else { 0.0 };
    }
    m
}

const MS: u64 = 1_000_000;
const T0: u64 = 5_000_000_000_000; // an uptime of 5000 s: times far from zero

#[test]
fn a_clean_stream_converges_and_detects_once() {
    let r = robot();
    let mut p = Processor::new(r.clone(), &config(2.0), "test", 100.0).unwrap();
    let mut detections = 0;
    for k in 0..400u64 {
        let push = if k >= 200 { 10.0 } else { 0.0 };
        let a = p.process(&sample(&r, k, T0 + k * MS, push, 3), false);
        assert_eq!(
            a.msg.status,
            0,
            "k = {k}: {:?}",
            status::names(a.msg.status)
        );
        assert_eq!(a.msg.seq, k);
        detections += a.msg.new_collision as u32;
        if k < 200 {
            assert!(
                a.msg.residual[..7].iter().all(|x| x.abs() < 1e-6),
                "k = {k}: {:?}",
                &a.msg.residual[..7]
            );
            assert_eq!(a.msg.collision, 0);
        }
    }
    assert_eq!(detections, 1);
    let last = p
        .process(&sample(&r, 400, T0 + 400 * MS, 10.0, 3), false)
        .msg;
    assert!(
        (last.residual[3] - 10.0).abs() < 1e-3,
        "{}",
        last.residual[3]
    );
    assert_eq!(last.collision, 1);
    assert_eq!(last.collision_joints, 1 << 3);
    assert_eq!(last.contact_body, 3);
    assert_eq!(last.contact_link_name(), "lwr_link_4");
    // mu = 10 (1 - exp(-50 t)) crosses 2 N m 4.5 ms after the push began at 200 ms
    assert!(
        last.collision_stamp_ns >= T0 + 204 * MS && last.collision_stamp_ns <= T0 + 206 * MS,
        "{}",
        last.collision_stamp_ns - T0
    );
    assert_eq!(p.counters.detections, 1);
}

#[test]
fn refused_samples_are_answered_flagged_and_leave_the_observer_untouched() {
    let r = robot();
    let mut clean = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
    let mut faulty = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
    let mut k_faulty = 0u64;
    // the faulty stream counts its own cycles: a bad cycle half a period before some good ones
    let mut fs = 0u64;
    for k in 0..300u64 {
        let push = if k >= 100 { 5.0 } else { 0.0 };
        let good = sample(&r, k, T0 + k * MS, push, 1);
        let a = clean.process(&good, false).msg;
        if k % 10 == 5 {
            let mut bad = sample(&r, fs, T0 + k * MS - MS / 2, push, 1);
            let (expect, what) = match (k / 10) % 5 {
                0 => {
                    bad.qd[2] = f64::NAN;
                    (status::NON_FINITE, "NaN")
                }
                1 => {
                    bad.q[0] = 100.0;
                    (status::OUT_OF_RANGE, "out of range")
                }
                2 => {
                    bad.dof = 6;
                    (status::WRONG_DOF, "wrong dof")
                }
                3 => {
                    bad.fields = fields::Q;
                    (status::MISSING_FIELDS, "missing")
                }
                _ => {
                    bad.tau_j[6] = f64::INFINITY;
                    (status::NON_FINITE, "inf")
                }
            };
            let b = faulty.process(&bad, false).msg;
            assert_eq!(b.status, expect, "{what}: {:?}", status::names(b.status));
            assert!(
                b.residual.iter().all(|x| x.is_nan()),
                "{what}: a refused sample has no estimate"
            );
            assert_eq!(b.seq, fs);
            fs += 1;
            k_faulty += 1;
        }
        let mut good_f = good;
        good_f.seq = fs;
        fs += 1;
        let f = faulty.process(&good_f, false).msg;
        assert_eq!(f.status, 0, "k = {k}: {:?}", status::names(f.status));
        assert_eq!(
            &f.residual[..7],
            &a.residual[..7],
            "k = {k}: the refused samples changed the observer"
        );
    }
    assert_eq!(faulty.counters.refused, k_faulty);
    assert_eq!(clean.counters.refused, 0);
}

#[test]
fn a_sequence_gap_integrates_over_the_real_time() {
    let r = robot();
    // the reference sees every sample; the gappy stream misses cycles 150..=159
    let mut all = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
    let mut gappy = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
    for k in 0..400u64 {
        let push = if k >= 100 { 8.0 } else { 0.0 };
        let s = sample(&r, k, T0 + k * MS, push, 5);
        let a = all.process(&s, false).msg;
        if (150..160).contains(&k) {
            continue;
        }
        let g = gappy.process(&s, false).msg;
        if k == 160 {
            assert_eq!(g.status, status::GAP);
            assert_eq!(g.gap, 10);
            assert_eq!(g.missed, 10);
        } else {
            assert_eq!(g.status, 0);
        }
        if k > 300 {
            // both converge to the same tau_ext: the gap was integrated over 11 ms
            assert!((g.residual[5] - a.residual[5]).abs() < 1e-6, "k = {k}");
        }
    }
    assert_eq!(gappy.counters.missed, 10);
}

#[test]
fn duplicates_and_reordered_samples_are_not_processed() {
    let r = robot();
    let mut p = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
    let mut reference = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
    for k in 0..100u64 {
        let s = sample(&r, k, T0 + k * MS, if k > 20 { 3.0 } else { 0.0 }, 2);
        let a = reference.process(&s, false).msg;
        let b = p.process(&s, false).msg;
        assert_eq!(&a.residual[..7], &b.residual[..7]);
        if k == 50 {
            let d = p.process(&s, false).msg;
            assert_eq!(d.status, status::DUPLICATE);
            let old = sample(&r, k - 3, T0 + (k - 3) * MS, 3.0, 2);
            let o = p.process(&old, false).msg;
            assert_eq!(o.status, status::REORDERED);
            assert_eq!(o.seq, k - 3);
        }
    }
    assert_eq!((p.counters.duplicates, p.counters.reordered), (1, 1));
}

#[test]
fn restarts_reinitialise_the_observer() {
    let r = robot();
    let mut p = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
    for k in 0..200u64 {
        p.process(&sample(&r, k, T0 + k * MS, 4.0, 1), false);
    }
    // 1. seq restarts from 0 (the publisher process came back)
    let a = p.process(&sample(&r, 0, T0 + 250 * MS, 0.0, 1), false).msg;
    assert_eq!(a.status, status::RESTARTED);
    assert!(
        a.residual[..7].iter().all(|x| x.abs() < 1e-9),
        "re-initialised at the new sample: {:?}",
        &a.residual[..7]
    );
    // 2. a new publisher (the transport says so), seq continuing
    for k in 1..50u64 {
        p.process(&sample(&r, k, T0 + (250 + k) * MS, 0.0, 1), false);
    }
    let b = p.process(&sample(&r, 50, T0 + 300 * MS, 0.0, 1), true).msg;
    assert_eq!(b.status, status::RESTARTED);
    // 3. a silence longer than max_gap_ms (100 ms): the first sample after it is held back,
    // the second confirms the new time and restarts
    let c = p.process(&sample(&r, 51, T0 + 500 * MS, 0.0, 1), false).msg;
    assert_eq!(c.status, status::BAD_TIME);
    let c = p.process(&sample(&r, 52, T0 + 501 * MS, 0.0, 1), false).msg;
    assert_eq!(c.status, status::RESTARTED);
    // a gap shorter than max_gap_ms is a gap, not a restart
    let d = p.process(&sample(&r, 60, T0 + 509 * MS, 0.0, 1), false).msg;
    assert_eq!(d.status, status::GAP);
    assert_eq!(p.counters.restarts, 3);
}

#[test]
fn time_that_does_not_advance_is_refused() {
    let r = robot();
    let mut p = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
    p.process(&sample(&r, 0, T0, 0.0, 0), false);
    p.process(&sample(&r, 1, T0 + MS, 0.0, 0), false);
    let a = p.process(&sample(&r, 2, T0 + MS, 0.0, 0), false).msg;
    assert_eq!(
        a.status & status::BAD_TIME,
        status::BAD_TIME,
        "{:?}",
        status::names(a.status)
    );
    // and the stream goes on (the refused sample was received: no gap)
    let b = p.process(&sample(&r, 3, T0 + 3 * MS, 0.0, 0), false).msg;
    assert_eq!(b.status, 0);
}

#[test]
fn a_stream_that_starts_with_bad_samples_starts_at_the_first_good_one() {
    let r = robot();
    let mut p = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
    let mut bad = sample(&r, 0, T0, 0.0, 0);
    bad.q[1] = f64::NAN;
    assert_eq!(p.process(&bad, false).msg.status, status::NON_FINITE);
    let mut wrong = sample(&r, 1, T0 + MS, 0.0, 0);
    wrong.dof = 3;
    assert_eq!(p.process(&wrong, false).msg.status, status::WRONG_DOF);
    let a = p.process(&sample(&r, 2, T0 + 2 * MS, 0.0, 0), false).msg;
    assert_eq!(a.status, 0, "{:?}", status::names(a.status));
    let b = p.process(&sample(&r, 3, T0 + 3 * MS, 0.0, 0), false).msg;
    assert_eq!(b.status, 0);
}

#[test]
fn reset_clears_the_latch() {
    let r = robot();
    let mut p = Processor::new(r.clone(), &config(2.0), "test", 100.0).unwrap();
    for k in 0..200u64 {
        p.process(
            &sample(
                &r,
                k,
                T0 + k * MS,
                if (50..120).contains(&k) { 10.0 } else { 0.0 },
                3,
            ),
            false,
        );
    }
    // the push ended 80 ms ago (mu has decayed below the threshold): the latch holds
    let held = p
        .process(&sample(&r, 200, T0 + 200 * MS, 0.0, 3), false)
        .msg;
    assert_eq!(held.collision, 1);
    assert!(held.residual[3].abs() < 2.0);
    p.reset_detection();
    // the push is gone; the residual decays below the threshold and the latch stays clear
    let mut last = None;
    for k in 201..400u64 {
        last = Some(p.process(&sample(&r, k, T0 + k * MS, 0.0, 3), false).msg);
    }
    let last = last.unwrap();
    assert_eq!(last.collision, 0);
    assert_eq!(last.contact_body, -1);
}

/// One sample stamped far off (an hour ahead, or zero) is held back as BAD_TIME and the
/// stream goes on untouched, where it used to restart on it (and then refuse every later
/// sample until the clock caught up with the bad stamp, before that was mended).
#[test]
fn one_bad_stamp_costs_that_sample_only() {
    let r = robot();
    for bad_stamp in [T0 + 3_600_000 * MS, 0] {
        let mut p = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
        // the reference never sees cycle 11
        let mut clean = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
        for k in 0..100u64 {
            let s = sample(&r, k, T0 + k * MS, if k > 5 { 3.0 } else { 0.0 }, 0);
            if k == 11 {
                let mut bad = s;
                bad.stamp_ns = bad_stamp;
                let a = p.process(&bad, false).msg;
                assert_eq!(a.status, status::BAD_TIME, "{:?}", status::names(a.status));
                continue;
            }
            let a = p.process(&s, false).msg;
            assert_eq!(a.status, 0, "k = {k}: {:?}", status::names(a.status));
            let b = clean.process(&s, false).msg;
            assert_eq!(
                a.residual[..7],
                b.residual[..7],
                "k = {k}: the bad stamp moved the observer"
            );
        }
        assert_eq!((p.counters.restarts, p.counters.missed), (0, 0));
    }
    // A refused sample's stamp is not the stream's time: one just behind it is taken.
    let mut p = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
    for k in 0..10u64 {
        p.process(&sample(&r, k, T0 + k * MS, 0.0, 0), false);
    }
    let mut nan = sample(&r, 10, T0 + 50 * MS, 0.0, 0);
    nan.q[0] = f64::NAN;
    assert_eq!(p.process(&nan, false).msg.status, status::NON_FINITE);
    let d = p.process(&sample(&r, 11, T0 + 11 * MS, 0.0, 0), false).msg;
    assert_eq!(d.status, 0, "{:?}", status::names(d.status));
}

/// A late sample after a refused one is reordered, not a publisher counting again (the
/// seq and the stamp compared are those of the last sample in order, refused or not).
#[test]
fn a_late_sample_after_a_refused_one_is_reordered() {
    let r = robot();
    let mut p = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
    for k in 0..10u64 {
        p.process(&sample(&r, k, T0 + k * MS, 0.0, 0), false);
    }
    let mut nan = sample(&r, 11, T0 + 11 * MS, 0.0, 0);
    nan.qd[0] = f64::NAN;
    assert_eq!(
        p.process(&nan, false).msg.status,
        status::GAP | status::NON_FINITE
    );
    let late = p.process(&sample(&r, 10, T0 + 10 * MS, 0.0, 0), false).msg;
    assert_eq!(
        late.status,
        status::REORDERED,
        "{:?}",
        status::names(late.status)
    );
    let next = p.process(&sample(&r, 12, T0 + 12 * MS, 0.0, 0), false).msg;
    assert_eq!(next.status, 0, "{:?}", status::names(next.status));
    assert_eq!((p.counters.missed, p.counters.restarts), (1, 0));
}

/// A restart whose sample is refused (a new publisher sending the wrong joint count, or a NaN)
/// leaves the stream as it was: no observer reset, and the old publisher's next sample goes
/// on.
#[test]
fn a_refused_restart_leaves_the_stream_alone() {
    let r = robot();
    let mut p = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
    let mut clean = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
    for k in 0..200u64 {
        let s = sample(&r, k, T0 + k * MS, if k > 50 { 4.0 } else { 0.0 }, 2);
        if k % 20 == 10 {
            // refused before the monitor sees it, or by the monitor after the reset (which
            // restart_step then undoes)
            let mut stray = s;
            stray.seq = 7;
            let expect = if k % 40 == 10 {
                stray.dof = 6;
                status::WRONG_DOF
            } else {
                stray.qd[1] = f64::NAN;
                status::NON_FINITE
            };
            let a = p.process(&stray, true).msg;
            assert_eq!(a.status, expect, "{:?}", status::names(a.status));
        }
        let a = p.process(&s, false).msg;
        let b = clean.process(&s, false).msg;
        assert_eq!(a.status, 0, "k = {k}: {:?}", status::names(a.status));
        assert_eq!(a.residual[..7], b.residual[..7], "k = {k}");
    }
    assert_eq!(p.counters.restarts, 0);
}

/// A publisher that counts `seq` from 0 again while its time goes on restarted, however
/// few samples it had sent: its samples are taken, not refused as reordered.
#[test]
fn a_publisher_counting_again_is_a_restart() {
    let r = robot();
    let mut p = Processor::new(r.clone(), &config(100.0), "test", 100.0).unwrap();
    for k in 0..30u64 {
        p.process(&sample(&r, k, T0 + k * MS, 0.0, 0), false);
    }
    let a = p.process(&sample(&r, 0, T0 + 31 * MS, 0.0, 0), false).msg;
    assert_eq!(a.status, status::RESTARTED, "{:?}", status::names(a.status));
    for k in 1..30u64 {
        let b = p
            .process(&sample(&r, k, T0 + (31 + k) * MS, 0.0, 0), false)
            .msg;
        assert_eq!(b.status, 0, "k = {k}: {:?}", status::names(b.status));
    }
    assert_eq!(p.counters.reordered, 0);
    // A seq that leaps to the end of its range is a gap; the count of missed cycles saturates.
    p.process(&sample(&r, 1000, T0 + 70 * MS, 0.0, 0), false);
    let c = p
        .process(&sample(&r, u64::MAX, T0 + 71 * MS, 0.0, 0), false)
        .msg;
    assert_eq!(c.status, status::GAP);
    assert_eq!(p.counters.missed, u64::MAX - 31);
    p.process(&sample(&r, 0, T0 + 72 * MS, 0.0, 0), false);
    let d = p.process(&sample(&r, 40, T0 + 73 * MS, 0.0, 0), false).msg;
    assert_eq!((d.status, d.gap), (status::GAP, 39));
    assert_eq!(p.counters.missed, u64::MAX);
}

/// The latched collision keeps the stamp of its first crossing across a restart (which moves
/// the stream's time origin), and a refused sample's answer carries no wrench or point.
#[test]
fn the_collision_stamp_survives_a_restart_and_refusals_carry_no_estimate() {
    let r = robot();
    let mut p = Processor::new(r.clone(), &config(2.0), "test", 100.0).unwrap();
    for k in 0..300u64 {
        p.process(
            &sample(&r, k, T0 + k * MS, if k >= 200 { 10.0 } else { 0.0 }, 3),
            false,
        );
    }
    let a = p
        .process(&sample(&r, 300, T0 + 300 * MS, 10.0, 3), false)
        .msg;
    assert_eq!(a.collision, 1);
    assert_eq!(a.has_wrench, 1);
    let stamp = a.collision_stamp_ns;
    assert!(
        (T0 + 204 * MS..=T0 + 206 * MS).contains(&stamp),
        "{}",
        stamp - T0
    );
    let mut nan = sample(&r, 301, T0 + 301 * MS, 10.0, 3);
    nan.tau_j[2] = f64::NAN;
    let b = p.process(&nan, false).msg;
    assert_eq!(b.status, status::NON_FINITE);
    assert_eq!((b.collision, b.has_wrench, b.has_point), (1, 0, 0));
    // a new publisher a second later, the push still on: the latch and its stamp hold
    for k in 0..50u64 {
        let c = p
            .process(&sample(&r, k, T0 + (1000 + k) * MS, 10.0, 3), k == 0)
            .msg;
        assert_eq!(c.collision, 1);
        assert_eq!(c.collision_stamp_ns, stamp, "k = {k}");
    }
    // after a reset, the push still on, the next collision has a stamp of its own
    p.reset_detection();
    let d = p
        .process(&sample(&r, 50, T0 + 1050 * MS, 10.0, 3), false)
        .msg;
    assert_eq!((d.new_collision, d.collision_stamp_ns), (1, T0 + 1050 * MS));
}

/// The stream follows the newest publisher whose sample the monitor took: while a replaced
/// one goes on publishing (a controller being restarted briefly runs twice), its samples
/// are answered as REPLACED and leave the observer alone, where every switch used to restart
/// it; a stray publisher whose samples are all refused never takes the stream; once the new
/// one has been silent longer than max_gap (by the stamps), an old one takes it back.
#[test]
fn the_newest_publisher_has_the_stream() {
    use collisense_service::processor::{Publishers, Source};
    let mut p = Publishers::<u32>::new(100.0);
    assert_eq!(p.classify(1, 0), Source::New);
    p.took(1, 0);
    assert_eq!(p.classify(1, MS), Source::Current);
    p.took(1, MS);
    // 2 sends, but the monitor refuses it: 1 keeps the stream
    assert_eq!(p.classify(2, 2 * MS), Source::New);
    assert_eq!(p.classify(1, 3 * MS), Source::Current);
    p.took(1, 3 * MS);
    assert_eq!(p.classify(2, 4 * MS), Source::New);
    p.took(2, 4 * MS);
    assert_eq!(p.classify(1, 5 * MS), Source::Replaced);
    assert_eq!(p.classify(2, 6 * MS), Source::Current);
    p.took(2, 6 * MS);
    assert_eq!(p.classify(1, 50 * MS), Source::Replaced);
    // 2's last sample was at 6 ms: 1 is back after max_gap
    assert_eq!(p.classify(1, 107 * MS), Source::New);
    p.took(1, 107 * MS);
    assert_eq!(p.classify(2, 108 * MS), Source::Replaced);
    assert_eq!(p.classify(3, 109 * MS), Source::New);

    // In the processor: a stream that switches publishers at k = 100 during a push, with and
    // without the old controller's interleaved samples: the same residual, bit for bit.
    let r = robot();
    let mut reference = Processor::new(r.clone(), &config(2.0), "test", 100.0).unwrap();
    let mut both = Processor::new(r.clone(), &config(2.0), "test", 100.0).unwrap();
    let mut pubs = Publishers::<u32>::new(100.0);
    let mut detected = 0;
    for k in 0..300u64 {
        let push = if k >= 80 { 10.0 } else { 0.0 };
        let s = sample(&r, k, T0 + k * MS, push, 3);
        let a = reference.process(&s, k == 100).msg;
        let id = if k < 100 { 1 } else { 2 };
        let src = pubs.classify(id, s.stamp_ns);
        let b = both.process(&s, src == Source::New && k > 0).msg;
        if b.status & status::REFUSED == 0 {
            pubs.took(id, s.stamp_ns);
        }
        assert_eq!(a.residual[..7], b.residual[..7], "k = {k}");
        assert_eq!(a.status, b.status, "k = {k}");
        detected += b.new_collision as u32;
        if k >= 100 {
            // the old controller's last samples, half a cycle later
            let old = sample(&r, 1000 + k, s.stamp_ns + MS / 2, push, 3);
            assert_eq!(pubs.classify(1, old.stamp_ns), Source::Replaced);
            let o = both.replaced(&old).msg;
            assert_eq!(o.status, status::REPLACED);
            assert!(o.residual.iter().all(|x| x.is_nan()));
        }
    }
    assert_eq!(detected, 1);
    assert_eq!(both.counters.restarts, 1);
    assert_eq!(both.counters.refused, 200);
}

/// With isolation and a wrist sensor link both configured, the answer's wrench is the
/// isolated link's, the link its name says (the wrist sensor's used to overwrite it); with
/// isolation off, it is the wrist sensor's.
#[test]
fn the_wrench_belongs_to_the_link_named() {
    let r = robot();
    let mut both = config(2.0);
    both.wrench_link = Some("lwr_flange".into());
    let mut wrist_only = both.clone();
    wrist_only.isolation = false;
    let iso_only = config(2.0);
    let mut last = Vec::new();
    for cfg in [&both, &iso_only, &wrist_only] {
        let mut p = Processor::new(r.clone(), cfg, "test", 100.0).unwrap();
        let mut a = None;
        for k in 0..300u64 {
            let push = if k >= 200 { 10.0 } else { 0.0 };
            a = Some(p.process(&sample(&r, k, T0 + k * MS, push, 3), false).msg);
        }
        let a = a.unwrap();
        assert_eq!((a.collision, a.has_wrench), (1, 1));
        last.push(a);
    }
    let (b, i, w) = (&last[0], &last[1], &last[2]);
    assert_eq!(b.contact_link_name(), "lwr_link_4");
    assert_eq!(
        (b.force, b.moment),
        (i.force, i.moment),
        "the isolated link's wrench"
    );
    assert_eq!(w.contact_link_name(), "");
    assert_ne!(w.force, i.force, "the wrist sensor's wrench is another one");
}

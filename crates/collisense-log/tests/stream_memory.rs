//! Streaming a killed recording holds about a chunk, not the file: a global allocator follows
//! the heap's peak during `JointStateStream::open` and `for_each`, against that of reading
//! its joint states whole. One test in its own binary, so no other test's allocations count.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use collisense_log::*;

struct Peak;

static NOW: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grow(n: usize) {
    let now = NOW.fetch_add(n, Ordering::SeqCst) + n;
    PEAK.fetch_max(now, Ordering::SeqCst);
}

// SAFETY: every call is forwarded to the system allocator unchanged; only sizes are counted.
unsafe impl GlobalAlloc for Peak {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        grow(layout.size());
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        NOW.fetch_sub(layout.size(), Ordering::SeqCst);
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        grow(new_size);
        NOW.fetch_sub(layout.size(), Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Peak = Peak;

/// The heap's peak above where it stood, while `f` runs.
fn peak_during<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let base = NOW.load(Ordering::SeqCst);
    PEAK.store(base, Ordering::SeqCst);
    let out = f();
    (out, PEAK.load(Ordering::SeqCst) - base)
}

#[test]
fn a_cut_recording_streams_in_memory_of_a_few_chunks() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.mcap");
    let n = 7;
    let names: Vec<String> = (1..=n).map(|i| format!("joint_{i}")).collect();
    let mut rec = Recorder::create(&path, &names, &RecordOptions::default()).unwrap();
    let samples = 60_000;
    for k in 0..samples {
        let t = k as f64 * 1e-3;
        let v = |j: usize, f: f64| -> Vec<f64> {
            (0..n)
                .map(|i| (f * t + (i + j) as f64).sin() * 1.234_567_89)
                .collect()
        };
        rec.joint_state(&JointStateMsg {
            timestamp: Stamp::from_secs(t),
            t: Some(t),
            q: v(0, 1.1),
            qd: v(1, 2.3),
            theta: v(2, 1.7),
            theta_dot: v(3, 0.9),
            tau_m: v(4, 3.1),
            tau_j: v(5, 2.9),
        })
        .unwrap();
        // Other channels go to the writer's chunk in progress, as a simulation's do.
        rec.ground_truth(&GroundTruthMsg {
            timestamp: Stamp::from_secs(t),
            tau_ext: v(6, 0.5),
            q: v(0, 1.1),
            qd: v(1, 2.3),
            contacts: Vec::new(),
        })
        .unwrap();
    }
    // The process dies: no summary, and the file ends wherever the writer's buffer last
    // went to disk, inside the chunk in progress (its length still u64::MAX).
    std::mem::forget(rec);
    let cut = path;
    let size = std::fs::metadata(&cut).unwrap().len() as usize;

    let (whole, whole_peak) = peak_during(|| read_joint_states(&cut).unwrap());
    let ((len, seen, same), stream_peak) = peak_during(|| {
        let s = JointStateStream::open(&cut).unwrap();
        assert!(s.info.truncated);
        let len = s.len;
        // Compared as they come, not collected: the stream's memory is measured.
        let mut same = 0usize;
        let seen = s
            .for_each(|k, m| {
                same += usize::from(whole.joint_states.get(k) == Some(m));
                true
            })
            .unwrap();
        (len, seen, same)
    });
    println!(
        "killed file {:.1} MB, {} joint states: peak heap {:.1} MB read whole, {:.2} MB streamed",
        size as f64 / 1e6,
        seen,
        whole_peak as f64 / 1e6,
        stream_peak as f64 / 1e6
    );
    assert!(seen > samples / 2, "{seen} joint states");
    assert_eq!(
        (len, seen, same),
        (whole.joint_states.len(), whole.joint_states.len(), seen)
    );
    // Read whole, every decoded state is in memory at once: at least their numbers.
    let numbers = seen * 6 * n * 8;
    assert!(
        whole_peak > numbers,
        "{whole_peak} bytes for {numbers} bytes of numbers"
    );
    // Streamed: a chunk being read, a few batches in flight, whatever the file's size.
    assert!(
        stream_peak < 8 << 20 && stream_peak < size / 4,
        "{stream_peak} bytes to stream a {size}-byte file"
    );
}

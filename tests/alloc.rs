//! The closed-loop step allocates nothing on the heap: a counting global allocator sees no
//! allocation during a whole run with a no-op recorder.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn closed_loop_run_allocates_nothing() {
    let text = twip::paper::EMBEDDED_DECOUPLED[1].1; // continuous disturbance: every term active
    let scenario =
        twip::scenario::Scenario::from_toml(text, std::path::Path::new("continuous.toml"))
            .expect("valid");
    for kind in [
        twip::ismc::ControllerKind::Ismc,
        twip::ismc::ControllerKind::StateFeedback,
    ] {
        let cl = scenario.closed_loop(kind);
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        let summary = twip::simulate::simulate(&cl, &scenario.sim, &mut ()).expect("runs");
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        println!(
            "{}: {} steps, {} allocations",
            kind.name(),
            scenario.sim.steps,
            after - before
        );
        assert!(summary.outcome.completed());
        assert_eq!(after, before, "the run allocated");
    }
    // The counter works: a Vec allocates.
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > before && v.len() == 16);
}

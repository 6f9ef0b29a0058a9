//! The closed-loop step allocates nothing on the heap: a counting global allocator sees no
//! allocation on the simulating thread during a whole run with a no-op recorder.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // Per thread, so the test harness's own threads do not count.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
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
        let cl = scenario.closed_loop(kind).expect("no LQR needed");
        let before = allocations();
        let summary = twip::sim::simulate(&cl, &scenario.sim, &mut ()).expect("runs");
        let after = allocations();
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
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > before && v.len() == 16);
}

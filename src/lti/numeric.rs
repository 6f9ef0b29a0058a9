//! A numeric guard shared by every loop of the crate: values too small to matter are flushed
//! to zero.

/// Below this magnitude a state is set to zero after each step.
///
/// A stable loop at rest decays towards zero; once a state falls below about 1e-308 the
/// processor computes with subnormal numbers, and a step costs some 50 times more (a regulation
/// run reaches them after about 450 s). Nothing at 1e-100 can matter to an output, a torque or
/// an index (their products with any gain or with each other stay far above the subnormal
/// range, down to 1e-300 for three such factors), so states below it are flushed to exact zero,
/// which a loop keeps. Values above the threshold are untouched, bit for bit.
pub const FLUSH_BELOW: f64 = 1e-100;

/// Sets every value below [`FLUSH_BELOW`] in magnitude to zero (branch-free).
#[inline(always)]
pub fn flush_tiny(values: &mut [f64]) {
    for v in values.iter_mut() {
        *v = if v.abs() < FLUSH_BELOW { 0.0 } else { *v };
    }
}

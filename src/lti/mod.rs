//! General linear-system tools, for systems of any size in `DMatrix`: eigenvalues, numerical
//! rank, controllability and observability ([`analysis`]), pole placement ([`mod@place`]) and the
//! LQR ([`mod@lqr`]), the flush of values too small to matter ([`numeric`]) and packs of doubles for lane-parallel code ([`pack`]). Nothing here knows about the TWIP; the TWIP's own linear model is in the
//! plant layer (`plant::linearize`).

pub mod analysis;
pub mod lqr;
pub mod margins;
pub mod numeric;
pub mod pack;
pub mod place;

pub use analysis::{
    RANK_RTOL, controllability_matrix, controllability_rank, controllable_dimension, eigenvalues,
    observability_rank, rank, sort_poles,
};
pub use lqr::{Lqr, lqr, lyapunov};
pub use numeric::{FLUSH_BELOW, flush_tiny};
pub use place::{PlaceMethod, PlaceOptions, Placement, place, place_with};

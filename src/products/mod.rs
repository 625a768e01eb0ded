//! What a station submits, formed from a pass's labels: the pass trend fitted to the signal
//! and screened as the ILRS normal-point algorithm asks (`trend`), the bin length by the
//! target's altitude (`bins`), and the normal points with the pass statistics
//! (`normal_points`). `docs/algorithm.md` section 15 states each choice.

pub mod bins;
pub mod normal_points;
pub mod trend;

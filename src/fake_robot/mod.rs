//! The fake robot: its physics live in the core ([`walkgen_core::fake_robot`], re-exported
//! here), its process (`walkgen fake-robot`: the iceoryx2 ports and the loop) in [`process`].

pub use walkgen_core::fake_robot::*;

pub mod process;

//! ashlight: a low-level Vulkan renderer on ash. See docs/ARCHITECTURE.md for the map of rooms.

pub mod bench;
pub mod cli;
pub mod output;
pub mod profile;
pub mod reference;
pub mod render;
pub mod scene;
pub mod stress;
#[doc(hidden)]
pub mod testing;
pub mod viewer;
pub mod vk;

//! One module per command: its arguments (`cli.rs`) in, its work done.

pub(crate) mod bake;
pub(crate) mod compare;
pub(crate) mod export_mitsuba;
pub(crate) mod info;
pub(crate) mod merge;
pub(crate) mod normalmap;
pub(crate) mod plan;
pub(crate) mod preview;
pub(crate) mod render;
pub(crate) mod unwrap;

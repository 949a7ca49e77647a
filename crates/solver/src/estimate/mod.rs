//! How far a bake is from the truth: the bake's predicted error by its parts and the density
//! advice, the correlation of a denoised map's texel errors, and the image metrics against
//! references (the error against the truth from two independent reference halves).

pub mod compare;
pub mod correlation;
pub mod predict;

//! The light map itself: the texels a page holds and their sample points, the page after the
//! integrator (`PageResult`), dilation, seam stitching, the directional planes' projection and
//! reconstruction, and the light-map files (EXR, PNG, masks).

pub mod dilate;
pub mod directional;
pub mod files;
pub mod page;
pub mod raster;
pub mod seams;

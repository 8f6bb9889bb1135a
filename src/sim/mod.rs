//! The simulated world: the gantry or a URDF arm, its camera, image moments, scene objects, geometry.
//! Knows nothing of the language; the runtime drives it.

pub mod arm;
pub mod camera;
pub mod fov;
pub mod gantry;
pub mod geometry;
pub mod image2d;
pub mod moments;
pub mod scene;
pub mod view;
pub mod world;

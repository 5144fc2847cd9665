//! Environment maps: loading, cleaning, and approximating them by `N` directional lights.
//!
//! Plain Rust, no Vulkan. The data flows
//! file -> [`EnvMap::load`] (decoded and sanitised) -> [`EnvMap::scaled`] /
//! [`EnvMap::rotated_y`] (the scene's `environment.intensity` and `rotation_deg`) ->
//! [`extract_lights`] -> [`LightSet`] for the renderer.
//!
//! # Conventions (from the contract)
//!
//! * Lat-long maps, row 0 at the top (+Y). A unit direction `d` (from the scene toward the
//!   environment) has `u = atan2(d.x, -d.z) / 2pi` wrapped into [0, 1) and `v = acos(d.y) / pi`;
//!   texel `(i, j)` has its centre at `((i + 0.5) / W, (j + 0.5) / H)`.
//! * A texel's solid angle is `dw = (2pi / W) (pi / H) sin(theta)`; integrals are
//!   `sum L dw` (so a constant map integrates to 4 pi L only up to the midpoint rule's
//!   error, about `1e-5` relative at 256 rows).
//! * A light's `dir` points toward the light; its `rgb` is `E_i = sum L dw` over what it
//!   stands for.
//! * [`EnvMap::radiance`] interpolates bilinearly.
//!
//! # Cleaning
//!
//! Decoded maps may hold NaN, infinite and negative values (lossy DWA compression rings
//! around bright sources). [`EnvMap::sanitize`] replaces them, keeping the map's integral,
//! by the rule documented in [`sanitize`]; the loader reports what it replaced (the command
//! line warns about it once per file). Reference renders
//! must use the map as cleaned here ([`EnvMap::write_exr`]).
//!
//! # Black maps
//!
//! A map without energy gives one light of zero energy pointing up (+Y): never an empty set,
//! so a renderer always has a light to bind and never divides by a light count of zero.

mod error;
mod glossy;
pub use glossy::Tails;
mod irradiance;
mod lights;
mod load;
mod map;
mod mip_chain;
mod plot;
pub mod sanitize;
mod write;

pub use error::EnvError;
pub use irradiance::{irradiance_error, IrradianceProbe};
pub use lights::uniform::grid as uniform_grid;
pub use lights::{
    extract_lights, extract_lights_with, ExtractOptions, Light, LightPosition, LightSet, Method,
    Partition, MAX_EXTRACTED_LIGHTS,
};
pub use load::MAX_PIXELS;
pub(crate) use load::WRITABLE_EXR_COMPRESSIONS;
pub use map::{direction_from_uv, luminance, uv_from_direction, EnvMap, Hemisphere, PolarCap};
pub use plot::{lights_image, plot_lights};
pub use sanitize::{SanitizeReport, MAX_RADIANCE};

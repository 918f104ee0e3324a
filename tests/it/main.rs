//! The core's integration tests, one module per concept, in one test binary:
//! one link of the library and its dependencies instead of one per file.

mod architecture;
mod conditioning;
mod control;
mod design;
mod dispersions;
mod docs;
mod engine;
mod exact;
mod factor;
mod gravity_germ;
mod integrator;
mod lanes;
mod lost_samples;
mod metrics;
mod model;
mod normal;
mod parts;
mod precision;
mod rng;
mod robust;
mod saturation;
mod sensitivity;
mod serial;
mod serial_refusals;
mod simd;
mod stats;
mod study;
mod two_commands;
mod urdf;
mod validation;
mod vendor;
mod wishart;

//! Pictures of bedding's rollouts and results, as bytes: data in, bytes out.
//!
//! - [`render`]: the rollout picture (top views before and after, side view, legend) as a PNG.
//! - [`plot`]: scientific figures (collections, training logs, evaluations, summaries) as PNGs.
//! - [`replay`]: 3-D replays of a rollout for Foxglove, as MCAP bytes.
//!
//! Nothing here opens a file by path or prints: callers pass plain typed data and write the returned bytes
//! themselves.

#![forbid(unsafe_code)]

mod font;
pub mod plot;
pub mod render;
pub mod replay;

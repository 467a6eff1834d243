//! The reports of a reproduction run: `RESULTS.md` ([`markdown`]), `results.json` ([`json`]) and the notes on
//! where and why a target falls short of the paper ([`notes`]); the spread over several seeds ([`seeds`]).

pub mod json;
pub mod markdown;
pub mod notes;
pub mod seeds;

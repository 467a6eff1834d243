//! `results.json`: the command, the budget and every target's measurements, as one JSON document.

use serde_json::json;

use crate::pipeline::budget::Budget;
use crate::pipeline::results::TargetResult;

/// The `results.json` document of a run so far: `build` the build that ran it ([`crate::BUILD`]), `complete`
/// once every target is done; `wall_s` the run's wall time so far, seconds.
pub fn results_json(
    command: &str,
    budget: &Budget,
    results: &[TargetResult],
    wall_s: f64,
    complete: bool,
) -> serde_json::Value {
    json!({
        "command": command,
        "build": crate::BUILD,
        "budget": budget,
        "targets": results,
        "wall_s": wall_s,
        "complete": complete,
    })
}

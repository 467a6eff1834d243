//! The canonical form of a configuration, the one every fingerprint hashes: collection headers' `config_hash`,
//! evaluation reports' `inputs_fnv1a`, PPO checkpoints' simulator configuration.
//!
//! Settings are added over time. Each new key's default reproduces, bit for bit, what bedding did before the key
//! existed (the fingerprint test, `cargo run --release -p task --example fingerprint`, and the determinism tests
//! hold those bits). So a file written before a key existed describes the same plan as a configuration that holds the
//! key at its default. The canonical form therefore leaves out the keys of [`LATER_KEYS`] while they hold their
//! defaults: older files keep matching their configuration, and any other value of a later key gives a new
//! fingerprint.

use serde_json::Value;

/// Keys added after the first collection files, reports and checkpoints were written, as (section, key). Their
/// defaults are taken from [`crate::config::Config::default`], never restated here.
pub const LATER_KEYS: [(&str, &str); 6] = [
    // The fidelity settings (docs/PHYSICS.md "The grasp", "Self-collision").
    ("rollout", "grasp"),
    ("rollout", "pinch_radius_m"),
    ("cloth", "self_collision"),
    ("cloth", "self_thickness_m"),
    ("cloth", "self_friction"),
    // The opt-in action spaces (docs/ACTIONS.md).
    ("rollout", "action_space"),
];

/// `json` (a configuration tree: the whole [`crate::config::Config`] or its task part, with sections at the top
/// level) without the later keys that hold their defaults in `defaults` (the same kind of tree, of the defaults).
pub fn canonical(json: &Value, defaults: &Value) -> Value {
    let mut out = json.clone();
    for (section, key) in LATER_KEYS {
        let default = defaults.get(section).and_then(|s| s.get(key));
        if let Some(Value::Object(fields)) = out.get_mut(section)
            && default.is_some()
            && fields.get(key) == default
        {
            fields.remove(key);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    #[test]
    fn a_later_key_at_its_default_is_left_out() {
        let defaults = json!({"cloth": {"self_collision": false, "damping": 0.1}});
        let config = json!({"cloth": {"self_collision": false, "damping": 0.1}});
        assert_eq!(
            canonical(&config, &defaults),
            json!({"cloth": {"damping": 0.1}})
        );
    }

    #[test]
    fn a_later_key_off_its_default_stays() {
        let defaults = json!({"cloth": {"self_collision": false}});
        let config = json!({"cloth": {"self_collision": true}});
        assert_eq!(canonical(&config, &defaults), config);
    }

    #[test]
    fn other_keys_at_their_defaults_stay() {
        let defaults = json!({"cloth": {"damping": 0.1}, "seed": 1});
        let config = json!({"cloth": {"damping": 0.1}, "seed": 1});
        assert_eq!(canonical(&config, &defaults), config);
    }
}

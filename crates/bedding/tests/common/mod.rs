//! Fixtures shared by the library's integration tests.

use bedding::model::DataProvenance;

/// The data provenance of a model made in a test (no real collection behind it).
pub fn provenance() -> DataProvenance {
    DataProvenance {
        file_fnv1a: "0123456789abcdef".into(),
        records: 10,
        pairs_selected: 4,
        pairs_train: 3,
        pairs_holdout: 1,
        poses_train: 3,
        poses_holdout: 1,
        collect_seed: 1,
        collect_config_hash: "fedcba9876543210".into(),
        files: Vec::new(),
    }
}

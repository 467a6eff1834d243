//! Collection files (JSON Lines: one [`Header`] line, then one [`RolloutRecord`] line per rollout): the records
//! ([`records`]) and the file side ([`mod@file`]: create, resume with torn-line repair, append a generation at a time,
//! lock, and the one reader every command uses).

pub mod file;
pub mod records;

pub use file::{CollectFile, Complete, Opened, read_complete, read_partial, to_bytes};
pub use records::{
    COLLECT_FORMAT, COLLECT_FORMAT_VERSION, Header, RolloutRecord, WarmStartRecord, fnv1a_hex,
    fnv1a_hex_of_parts, pose_seed,
};

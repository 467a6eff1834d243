//! The one-line messages both front ends give for refused input, worded with the command line's flag names.
//!
//! The Python package raises the very text `bedding` prints (a user can search one message, and the parity tests
//! compare them), so the mapping from a library field to the flag that sets it lives here, once. The errors carry
//! the field (`InvalidSetting { field, .. }`); nothing here edits a message's text.

use anyhow::anyhow;
use human::Target;
use policy::ppo::PpoError;
use policy::supervised::TrainError;

use crate::collect::Shard;
use crate::train::ppo::{PpoJobError, ResumeError};
use crate::train::supervised::SupervisedError;

/// The refusal of `--policy model` without `--model`, the same in both front ends.
pub const MODEL_POLICY_NEEDS_A_MODEL: &str =
    "--policy model needs --model MODEL (or use --policy random|oracle)";

/// A target name, alias or code 0-15, with a one-line error listing the valid names (`--target: ...`).
pub fn parse_target(text: &str) -> anyhow::Result<Target> {
    text.parse::<Target>().map_err(|e| anyhow!("--target: {e}"))
}

/// `K/N` with 0 <= K < N (`--shard`).
pub fn parse_shard(text: &str) -> anyhow::Result<Shard> {
    let parse = || -> Option<Shard> {
        let (k, n) = text.split_once('/')?;
        Some(Shard {
            index: k.trim().parse().ok()?,
            count: n.trim().parse().ok()?,
        })
    };
    match parse() {
        Some(s) if s.count >= 1 && s.index < s.count => Ok(s),
        _ => Err(anyhow!(
            "--shard: expected K/N with 0 <= K < N, got {text:?}"
        )),
    }
}

/// A refused supervised-training setting, named by the flag of `bedding train` that sets it.
pub fn train_error(e: TrainError) -> anyhow::Error {
    match e {
        TrainError::InvalidSetting { field, problem } => {
            let flag = match field {
                "holdout_fraction" => "--holdout",
                "min_reward" => "--min-reward",
                "batch_size" => "--batch-size",
                "learning_rate" => "--learning-rate",
                "epochs" => "--epochs",
                "pairs_per_pose" => "--pairs-per-pose",
                other => other,
            };
            anyhow!("invalid train config: {flag} {problem}")
        }
        other => anyhow::Error::new(other),
    }
}

/// A failed supervised training, with the flags that would help (`--min-reward`, `--holdout`) when too few pairs
/// passed the filter.
pub fn supervised_error(e: SupervisedError) -> anyhow::Error {
    match e {
        SupervisedError::TooFewPairs { .. } => {
            anyhow!("{e}: lower --min-reward, collect more, or use --holdout 0")
        }
        SupervisedError::Train(other) => train_error(other),
        other => anyhow::Error::new(other),
    }
}

/// A refused PPO job, named by the flag of `bedding train --algo ppo` that sets it.
pub fn ppo_job_error(e: PpoJobError) -> anyhow::Error {
    match e {
        PpoJobError::Config(PpoError::InvalidSetting { field, problem }) => {
            let flag = match field {
                "rollouts_per_iteration" => "--batch-rollouts",
                "epochs" => "--ppo-epochs",
                "entropy_coeff" => "--entropy-coeff",
                other => other,
            };
            anyhow!("invalid ppo config: {flag} {problem}")
        }
        PpoJobError::Config(e) => anyhow::Error::new(e),
        PpoJobError::NoRollouts => anyhow!("--rollouts must be at least 1"),
        PpoJobError::Resume(ResumeError::OtherSettings { preset }) => {
            anyhow!("--resume: the checkpoint was made with other PPO settings (--preset {preset})")
        }
        PpoJobError::Resume(ResumeError::OtherSimulator) => anyhow!(
            "--resume: the checkpoint was made with another simulator configuration (--config)"
        ),
        PpoJobError::Resume(e @ ResumeError::OtherActionSpace { .. }) => {
            anyhow!("--resume: {e} (--action-space)")
        }
        PpoJobError::Resume(e) => anyhow!("--resume: {e}"),
        PpoJobError::Other(e) => e,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shard_is_k_of_n_with_k_below_n() {
        let s = parse_shard(" 2 / 5").unwrap();
        assert_eq!((s.index, s.count), (2, 5));
        for bad in ["5/5", "0/0", "1", "a/2", "-1/2", ""] {
            assert_eq!(
                parse_shard(bad).unwrap_err().to_string(),
                format!("--shard: expected K/N with 0 <= K < N, got {bad:?}")
            );
        }
    }

    #[test]
    fn a_refused_setting_names_its_flag() {
        let e = train_error(TrainError::InvalidSetting {
            field: "batch_size",
            problem: "must be at least 1".into(),
        });
        assert_eq!(
            e.to_string(),
            "invalid train config: --batch-size must be at least 1"
        );
        let e = ppo_job_error(PpoJobError::Config(PpoError::InvalidSetting {
            field: "rollouts_per_iteration",
            problem: "must be at least 1".into(),
        }));
        assert_eq!(
            e.to_string(),
            "invalid ppo config: --batch-rollouts must be at least 1"
        );
    }

    #[test]
    fn a_checkpoint_of_another_run_names_the_flag_that_differs() {
        let e = ppo_job_error(PpoJobError::Resume(ResumeError::OtherSettings {
            preset: policy::ppo::Preset::Tuned,
        }));
        assert_eq!(
            e.to_string(),
            "--resume: the checkpoint was made with other PPO settings (--preset tuned)"
        );
        let e = ppo_job_error(PpoJobError::Resume(ResumeError::OtherSimulator));
        assert!(e.to_string().ends_with("configuration (--config)"), "{e}");
    }

    #[test]
    fn an_unknown_target_names_the_flag() {
        assert_eq!(parse_target("legs").unwrap(), Target::LowerLegs);
        assert!(
            parse_target("tail")
                .unwrap_err()
                .to_string()
                .starts_with("--target: ")
        );
    }
}

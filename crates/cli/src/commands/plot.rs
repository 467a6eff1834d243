//! `bedding plot FILE [--out PNG]`: a PNG figure of a collection file (JSON Lines), a training log (CSV) or an
//! evaluation report (`bedding eval --json`), recognised from its content. The file is read here (a collection
//! through the datafile reader) and handed to `viz` as typed data.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use bedding::dataset::COLLECT_FORMAT;
use bedding::evaluate::{Episode, EvalSummary};
use bedding::pipeline::figures::{collection, evaluation};
use serde_json::json;
use viz::plot::figures::{collect_figure, eval_figure, parse_csv, training_figure};
use viz::plot::{Figure, render_png};

/// Flags of `bedding plot`.
#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// A collection file (.jsonl), a training log (.train.csv, or a PPO log CSV) or an eval report
    /// (`bedding eval --json > FILE`).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Where to write the PNG (default: FILE with extension .png).
    #[arg(long, value_name = "PNG")]
    pub out: Option<PathBuf>,
}

/// What kind of file `bedding plot` was given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    /// A collection file (`bedding collect`, JSON Lines with a `bedding-collect` header).
    Collect,
    /// A training log CSV (`bedding train`'s `.train.csv`, or a PPO log).
    TrainingLog,
    /// An evaluation report (`bedding eval --json`).
    Eval,
}

/// The kind's name in reports.
fn kind_name(kind: FileKind) -> &'static str {
    match kind {
        FileKind::Collect => "collect",
        FileKind::TrainingLog => "training-log",
        FileKind::Eval => "eval",
    }
}

/// Recognises a file from its content: a JSON first line with `"format": "bedding-collect"` is a collection, a
/// JSON object with `episode_results` an evaluation, and a first line of comma-separated names a training log.
pub fn detect(text: &str) -> Result<FileKind> {
    let first = text.lines().next().unwrap_or("").trim();
    if first.starts_with('{') {
        if let Ok(v) = serde_json::from_str::<serde_json::Value>(first) {
            if v.get("format").and_then(|f| f.as_str()) == Some(COLLECT_FORMAT) {
                return Ok(FileKind::Collect);
            }
            if v.get("episode_results").is_some() {
                return Ok(FileKind::Eval);
            }
        }
        if let Ok(v) = serde_json::from_str::<serde_json::Value>(text)
            && v.get("episode_results").is_some()
        {
            return Ok(FileKind::Eval);
        }
        bail!(
            "a JSON file that is neither a collection (no \"format\": \"{COLLECT_FORMAT}\" header) nor an evaluation (no episode_results; write one with bedding eval --json)"
        );
    }
    let names_not_numbers = first.split(',').all(|c| c.trim().parse::<f64>().is_err());
    if !first.is_empty() && first.split(',').count() >= 2 && names_not_numbers {
        return Ok(FileKind::TrainingLog);
    }
    bail!(
        "not a collection (JSON Lines), a training log (CSV with a header) or an evaluation (JSON)"
    )
}

/// The figure of `file` (whose content is `text`) of the given kind; `name` (the file name) goes into the title.
fn figure_for(kind: FileKind, file: &Path, name: &str, text: &str) -> Result<Figure> {
    match kind {
        FileKind::Collect => {
            let (header, records) = bedding::dataset::read_partial(file)?;
            Ok(collect_figure(name, &collection(&header, &records)))
        }
        FileKind::TrainingLog => training_figure(name, &parse_csv(text)?),
        FileKind::Eval => {
            let value: serde_json::Value = serde_json::from_str(text).context("not valid JSON")?;
            let summary: EvalSummary = serde_json::from_value(value.clone())
                .context("not a bedding eval --json report (summary fields missing)")?;
            let episodes: Vec<Episode> = serde_json::from_value(
                value
                    .get("episode_results")
                    .cloned()
                    .context("no episode_results")?,
            )
            .context("episode_results: not a list of episodes")?;
            Ok(eval_figure(name, &evaluation(&summary, &episodes)))
        }
    }
}

/// Reads `file`, draws its figure and writes it to `out`; returns the kind and the image size in pixels.
pub fn plot_file(file: &Path, out: &Path) -> Result<(FileKind, (u32, u32))> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let kind = detect(&text).with_context(|| file.display().to_string())?;
    let name = file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let figure =
        figure_for(kind, file, &name, &text).with_context(|| file.display().to_string())?;
    let png = render_png(&figure)?;
    bedding::io::write_file(out, &png)?;
    Ok((kind, figure.size_px()))
}

/// Runs `bedding plot`.
pub fn run(args: &PlotArgs, json_output: bool) -> Result<ExitCode> {
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.file.with_extension("png"));
    if out == args.file {
        anyhow::bail!("--out {} would overwrite the input", out.display());
    }
    bedding::io::check_parent_dir(&out)?;
    let (kind, (w, h)) = plot_file(&args.file, &out)?;
    if json_output {
        let v = json!({
            "input": args.file.display().to_string(),
            "kind": kind_name(kind),
            "out": out.display().to_string(),
            "width_px": w,
            "height_px": h,
        });
        println!("{v}");
    } else {
        println!(
            "wrote {} ({} plot, {w} x {h} px)",
            out.display(),
            kind_name(kind)
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_are_recognised_from_their_content() {
        assert_eq!(
            detect("epoch,train_mse\n1,2\n").unwrap(),
            FileKind::TrainingLog
        );
        assert_eq!(
            detect("{\"format\":\"bedding-collect\",\"x\":1}\n").unwrap(),
            FileKind::Collect
        );
        assert_eq!(
            detect("{\n \"episode_results\": []\n}").unwrap(),
            FileKind::Eval
        );
        assert!(detect("{\"other\":1}").is_err());
        assert!(detect("1,2,3\n").is_err());
        assert!(detect("").is_err());
    }
}

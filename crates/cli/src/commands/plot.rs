//! `bedding plot FILE [--out PNG]`: a PNG figure of a collection file (JSON Lines), a training log (CSV) or an
//! evaluation report (`bedding eval --json`), recognised from its content.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use serde_json::json;

use crate::plot::figures::{FileKind, detect, figure_for};
use crate::plot::render_png;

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

/// The kind's name in reports.
fn kind_name(kind: FileKind) -> &'static str {
    match kind {
        FileKind::Collect => "collect",
        FileKind::TrainingLog => "training-log",
        FileKind::Eval => "eval",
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
    let figure = figure_for(kind, &name, &text).with_context(|| file.display().to_string())?;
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

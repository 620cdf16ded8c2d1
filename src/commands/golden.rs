//! `yanimoji golden check|bless`: the golden-image suite of `golden/manifest.toml`.

use std::path::PathBuf;

use anyhow::{bail, Context};
use clap::{Args, Subcommand};

use yanimoji::golden::{self, cases, Blessed, Manifest};

use super::Outcome;

/// Where the suite lives.
#[derive(Debug, Args)]
pub struct SuiteArgs {
    /// Cases to run (all when none are named).
    pub cases: Vec<String>,
    /// The manifest; goldens sit beside it and avatars are relative to its parent folder.
    #[arg(long, default_value = "golden/manifest.toml")]
    pub manifest: PathBuf,
    /// Where `check` writes artifacts, `results.json` and `report.html`.
    #[arg(long, default_value = "target/golden")]
    pub out_dir: PathBuf,
}

/// The `golden` subcommands.
#[derive(Debug, Subcommand)]
pub enum GoldenCommand {
    /// Render the cases and compare them with their goldens (exit 0 all pass, 1 differences,
    /// 2 errors); writes a self-contained HTML report.
    Check(SuiteArgs),
    /// Render the named cases (all when none) and rewrite their goldens; refused when CI is set.
    Bless(SuiteArgs),
}

/// Runs a `golden` subcommand.
pub fn run(command: GoldenCommand) -> anyhow::Result<Outcome> {
    let (args, blessing) = match command {
        GoldenCommand::Check(a) => (a, false),
        GoldenCommand::Bless(a) => (a, true),
    };
    let manifest = Manifest::read(&args.manifest)?;
    let golden_dir = args.manifest.parent().map(PathBuf::from).unwrap_or_else(|| PathBuf::from("."));
    let root = golden_dir.parent().map(PathBuf::from).unwrap_or_else(|| PathBuf::from("."));
    let root = if root.as_os_str().is_empty() { PathBuf::from(".") } else { root };
    let selected = manifest.select(&args.cases).map_err(anyhow::Error::msg)?;
    let produce = |case: &golden::Case, out: &std::path::Path| cases::produce(case, &root, out);
    if blessing {
        let done = golden::bless(&selected, &golden_dir, &args.out_dir.join("bless"), &produce)
            .map_err(anyhow::Error::msg)?;
        for outcome in done {
            match outcome {
                Blessed::Created(p) => println!("created   {}", p.display()),
                Blessed::Updated(p) => println!("updated   {}", p.display()),
                Blessed::Unchanged(p) => println!("unchanged {}", p.display()),
            }
        }
        return Ok(Outcome::Ok);
    }
    let report = golden::check(&manifest, &selected, &golden_dir, &args.out_dir, &produce)
        .map_err(anyhow::Error::msg)?;
    for case in &report.cases {
        let verdict = match (&case.verdict, &case.error) {
            (_, Some(e)) => format!("ERROR     {e}"),
            (Some(v), None) => {
                let c = case.comparison.as_ref().context("a verdict has measurements")?;
                format!(
                    "{:<16} max {:.2}, failing {:.4} %, mean {:.4}",
                    format!("{v:?}"),
                    c.max_diff,
                    100.0 * c.failing_fraction,
                    c.mean_diff
                )
            }
            (None, None) => "ERROR".into(),
        };
        println!("{:<24} {verdict}", case.name);
        if let Some(c) = &case.comparison {
            for f in &c.failures {
                println!("{:<24}   {f}", "");
            }
        }
    }
    for stray in &report.unreferenced {
        println!("unreferenced golden: {}", stray.display());
    }
    let passed = report.cases.iter().filter(|c| c.passed()).count();
    println!("{passed} passed, {} failed", report.cases.len() - passed);
    println!("report: {}", args.out_dir.join("report.html").display());
    match report.exit_code() {
        0 => Ok(Outcome::Ok),
        1 => Ok(Outcome::Differences),
        _ => bail!("some golden cases could not be checked"),
    }
}

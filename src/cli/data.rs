//! `fsac data`: writes the synthetic data sets that stand in for recorded robot data.

use super::fs::write_atomic_with;
use super::Status;
use crate::datagen::{write_reachability_csv, ReachModel};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Dataset {
    /// Object positions in the robot frame labelled unreachable / left arm /
    /// right arm by a PR2-class reach model with label noise (a stand-in for
    /// the paper's recorded data).
    Reachability,
}

#[derive(Debug, Args)]
pub struct DataArgs {
    #[arg(value_enum)]
    dataset: Dataset,
    /// Where to write the CSV.
    #[arg(short, long)]
    output: PathBuf,
    /// Rows to write.
    #[arg(long, default_value_t = 872)]
    rows: usize,
    /// Generator seed; the same seed gives the same bytes.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

pub fn run(args: DataArgs) -> Status {
    if let Err(s) = super::load::guard(&[&args.output], &[]) {
        return s;
    }
    // Streamed: 10^7 rows are 377 MB, never held in memory.
    let written = write_atomic_with(&args.output, |out| match args.dataset {
        Dataset::Reachability => {
            write_reachability_csv(args.rows, args.seed, &ReachModel::default(), out)
        }
    });
    match written {
        Ok(()) => Status::Ok,
        Err(e) => {
            eprintln!("error: cannot write `{}`: {e}", args.output.display());
            Status::Failed
        }
    }
}

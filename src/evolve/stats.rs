//! A scored individual, and the statistics the search records of each
//! generation and of each island (the history a checkpoint keeps and the
//! CLI writes as `*.stats.csv` and `*.islands.csv`).
//!
//! Below both the search and the islands' exchange, which use these types.

use crate::evolve::genome::Genome;
use serde::{Deserialize, Serialize};

/// A genome and its score in the generation it was last evaluated in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Individual {
    pub genome: Genome,
    /// Mean reward over the generation's trials.
    pub fitness: f64,
}

/// One line of the run's history (JSON lines or CSV).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerationStats {
    pub generation: u64,
    /// The portfolio run these statistics are of (0 with one run; in the
    /// run's overall history, the runs still going together).
    #[serde(default)]
    pub run: usize,
    pub best: f64,
    pub mean: f64,
    pub worst: f64,
    /// States of the best individual.
    pub best_states: usize,
    pub mean_states: f64,
    /// Trials played so far in the run (all generations).
    pub evaluations: u64,
    /// Trials played for this generation.
    #[serde(default)]
    pub trials: u64,
    /// Of those, the trials that ended in a fault (a fault scores 0, so a
    /// search whose every trial faults learns nothing: the run loop stops it).
    #[serde(default)]
    pub faults: u64,
    /// Wall time of the run so far, in seconds (the only field that varies between equal runs).
    pub elapsed: f64,
    /// The best individual's mean of each of the problem's metrics over
    /// this generation's trials, in the spec's order (none without metrics).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub metrics: Vec<f64>,
}

impl GenerationStats {
    /// Column names of [`GenerationStats::csv_row`] for a problem without metrics.
    pub const CSV_HEADER: &'static str =
        "generation,run,best,mean,worst,best_states,mean_states,evaluations,faults,elapsed";

    /// The header for a problem with these metrics: one column
    /// `metric_NAME` each after [`GenerationStats::CSV_HEADER`]'s (the
    /// prefix keeps a metric named `best` apart from the column `best`).
    pub fn csv_header(metrics: &[String]) -> String {
        let mut header = Self::CSV_HEADER.to_string();
        for name in metrics {
            header.push_str(",metric_");
            header.push_str(name);
        }
        header
    }

    /// One CSV line (no newline): floats in their shortest exact form,
    /// `elapsed` to the millisecond, then the metrics.
    pub fn csv_row(&self) -> String {
        let mut row = format!(
            "{},{},{},{},{},{},{},{},{},{:.3}",
            self.generation,
            self.run,
            self.best,
            self.mean,
            self.worst,
            self.best_states,
            self.mean_states,
            self.evaluations,
            self.faults,
            self.elapsed
        );
        for m in &self.metrics {
            row.push_str(&format!(",{m}"));
        }
        row
    }
}

/// One island in one generation (the second statistics file, `*.islands.csv`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IslandStats {
    pub generation: u64,
    pub island: usize,
    pub best: f64,
    pub mean: f64,
    pub worst: f64,
    pub best_states: usize,
    pub mean_states: f64,
}

impl IslandStats {
    /// Column names of [`IslandStats::csv_row`].
    pub const CSV_HEADER: &'static str =
        "generation,island,best,mean,worst,best_states,mean_states";

    /// The statistics of `island` (its slice of the population).
    pub fn of(generation: u64, island: usize, pop: &[Individual]) -> IslandStats {
        let n = pop.len().max(1) as f64;
        let mut best: Option<&Individual> = None;
        for i in pop {
            // The first of equal fitness, as the search's ranking picks it.
            if best.is_none_or(|b| i.fitness.total_cmp(&b.fitness).is_gt()) {
                best = Some(i);
            }
        }
        IslandStats {
            generation,
            island,
            best: best.map(|b| b.fitness).unwrap_or(0.0),
            mean: pop.iter().map(|i| i.fitness).sum::<f64>() / n,
            worst: pop.iter().map(|i| i.fitness).fold(f64::INFINITY, f64::min),
            best_states: best.map(|b| b.genome.len()).unwrap_or(0),
            mean_states: pop.iter().map(|i| i.genome.len() as f64).sum::<f64>() / n,
        }
    }

    /// One CSV line (no newline), floats in their shortest exact form.
    pub fn csv_row(&self) -> String {
        format!(
            "{},{},{},{},{},{},{}",
            self.generation,
            self.island,
            self.best,
            self.mean,
            self.worst,
            self.best_states,
            self.mean_states
        )
    }
}

//! `fsac dot` (an automaton as a Graphviz graph) and `fsac plot` (fitness curves as SVG).

use super::fs::write_atomic;
use super::load::{checked_fsa_reading, guard};
use super::Status;
use crate::export::dot::{to_dot, Drawing};
use crate::export::plot::{fitness_svg, PlotRow};
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct DotArgs {
    /// A .fsa file declaring an automaton.
    fsa: PathBuf,
    /// Write here instead of stdout.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Which automaton, when the file declares several.
    #[arg(long)]
    name: Option<String>,
    /// Draw each nested automaton as a cluster inside the state that runs it.
    #[arg(long)]
    expand: bool,
    /// Render SVG through Graphviz's `dot` (must be installed) instead of writing DOT.
    #[arg(long)]
    svg: bool,
}

pub fn dot(args: DotArgs, color: bool) -> Status {
    let (checked, idx, inputs) =
        match checked_fsa_reading(&args.fsa, args.name.as_deref(), color, &[]) {
            Ok(c) => c,
            Err(s) => return s,
        };
    if let Some(out) = &args.output {
        if let Err(s) = guard(&[out], &inputs) {
            return s;
        }
    }
    let item = &checked.fsas[idx];
    let shapes = checked.table.signatures();
    let nested = if args.expand {
        nested_drawings(&checked, &item.fsa, &shapes, 0)
    } else {
        Vec::new()
    };
    let text = to_dot(&Drawing {
        fsa: &item.fsa,
        skills: &shapes,
        nested,
    });
    let bytes = if args.svg {
        match render_svg(&text) {
            Ok(b) => b,
            Err(status) => return status,
        }
    } else {
        text.into_bytes()
    };
    output(args.output.as_deref(), &bytes)
}

/// The automata that states of `fsa` run, recursively (bounded: cyclic reuse is a check error).
fn nested_drawings<'a>(
    checked: &'a crate::check::Checked,
    fsa: &crate::fsa::Fsa,
    shapes: &'a [crate::fsa::SkillSig],
    depth: usize,
) -> Vec<(u32, Drawing<'a>)> {
    if depth > crate::check::limits::MAX_NESTING as usize {
        return Vec::new();
    }
    let mut res = Vec::new();
    for state in &fsa.states {
        let id = state.skill.0;
        if res.iter().any(|(i, _)| *i == id) {
            continue;
        }
        if let Some(inner) = checked.fsas.iter().find(|f| f.skill.0 == id) {
            let children = nested_drawings(checked, &inner.fsa, shapes, depth + 1);
            res.push((
                id,
                Drawing {
                    fsa: &inner.fsa,
                    skills: shapes,
                    nested: children,
                },
            ));
        }
    }
    res
}

fn render_svg(dot: &str) -> Result<Vec<u8>, Status> {
    let child = std::process::Command::new("dot")
        .arg("-Tsvg")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn();
    let mut child = match child {
        Ok(c) => c,
        Err(_) => {
            eprintln!("error: `--svg` needs Graphviz's `dot` program, which was not found");
            eprintln!("help: install Graphviz (Debian/Ubuntu: `apt-get install graphviz`, macOS: `brew install graphviz`), or write DOT without --svg and render it elsewhere");
            return Err(Status::Failed);
        }
    };
    if let Some(mut stdin) = child.stdin.take() {
        let _ = stdin.write_all(dot.as_bytes());
    }
    match child.wait_with_output() {
        Ok(out) if out.status.success() => Ok(out.stdout),
        Ok(out) => {
            eprintln!(
                "error: `dot` failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            );
            Err(Status::Failed)
        }
        Err(e) => {
            eprintln!("error: `dot` failed: {e}");
            Err(Status::Failed)
        }
    }
}

fn output(path: Option<&Path>, bytes: &[u8]) -> Status {
    match path {
        Some(p) => match write_atomic(p, bytes) {
            Ok(()) => Status::Ok,
            Err(e) => {
                eprintln!("error: cannot write `{}`: {e}", p.display());
                Status::Failed
            }
        },
        None => {
            super::out::bytes(bytes);
            Status::Ok
        }
    }
}

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The statistics `fsac evolve` wrote beside its output (`*.stats.csv`).
    stats: PathBuf,
    /// Where to write the SVG.
    #[arg(short, long, default_value = "fitness.svg")]
    output: PathBuf,
    /// The chart's title (default: the statistics file's name).
    #[arg(long)]
    title: Option<String>,
}

pub fn plot(args: PlotArgs) -> Status {
    let input: Vec<PathBuf> = std::fs::canonicalize(&args.stats).into_iter().collect();
    if let Err(s) = guard(&[&args.output], &input) {
        return s;
    }
    let text = match std::fs::read_to_string(&args.stats) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: cannot read `{}`: {e}", args.stats.display());
            return Status::Failed;
        }
    };
    let rows = match parse_stats(&text) {
        Ok(r) => r,
        Err((line, message)) => {
            eprintln!("error: {}:{line}: {message}", args.stats.display());
            return Status::Problems;
        }
    };
    let title = args.title.unwrap_or_else(|| {
        args.stats
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
    });
    output(Some(&args.output), fitness_svg(&rows, &title).as_bytes())
}

/// Reads the columns `generation`, `best`, `mean`, `best_states` by header
/// name; of several rows of one generation (a portfolio's runs), the best.
fn parse_stats(text: &str) -> Result<Vec<PlotRow>, (usize, String)> {
    let mut lines = text.lines().enumerate();
    let header: Vec<&str> = lines
        .next()
        .map(|(_, l)| l.split(',').map(str::trim).collect())
        .ok_or((1, "empty file".to_string()))?;
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or((1, format!("no `{name}` column in the header")))
    };
    let (g, b, m, s) = (
        col("generation")?,
        col("best")?,
        col("mean")?,
        col("best_states")?,
    );
    let mut res: Vec<PlotRow> = Vec::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let get = |c: usize| -> Result<f64, (usize, String)> {
            fields
                .get(c)
                .and_then(|f| f.parse::<f64>().ok())
                .ok_or((i + 1, format!("column {} is not a number", c + 1)))
        };
        let row = PlotRow {
            generation: get(g)?,
            best: get(b)?,
            mean: get(m)?,
            size: get(s)?,
        };
        // A portfolio writes a row per run and generation: the chart shows,
        // per generation, the run with the best individual.
        match res.last_mut() {
            Some(last) if last.generation == row.generation => {
                if row.best > last.best {
                    *last = row;
                }
            }
            _ => res.push(row),
        }
    }
    Ok(res)
}

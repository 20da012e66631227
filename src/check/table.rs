//! The skill table: what the checker understood of every skill in scope, for
//! people (`fsac check --table`) and for every later phase (JSON via serde).

use crate::fsa::ParamKind;
use crate::fsa::{SkillId, SkillSig};
use serde::Serialize;

/// Where a skill's behaviour comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Origin {
    /// A skill with a body in some `.fsa` file.
    Body,
    /// A `robot skill`: the robot implements it; its body simulates it.
    Robot,
    /// A skill declared without a body, implemented natively.
    Builtin,
    /// An `fsa` item used as a skill.
    Automaton,
}

impl Origin {
    pub fn as_str(self) -> &'static str {
        match self {
            Origin::Body => "body",
            Origin::Robot => "robot",
            Origin::Builtin => "builtin",
            Origin::Automaton => "automaton",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParamRow {
    pub name: String,
    /// The type as written (`real in 0.1..1`, `ctrnn(inputs: 3, ...)`).
    pub ty: String,
    pub genes: usize,
    pub kind: ParamKind,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SlotRow {
    pub name: String,
    pub ty: String,
}

/// One skill: its row index is its `SkillId`, the same index as in `Program::skills`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SkillRow {
    pub name: String,
    pub origin: Origin,
    /// Wired outcomes in declaration order (`Fsa` state `next[k]` follows it).
    pub wired: Vec<String>,
    pub exits: Vec<String>,
    pub params: Vec<ParamRow>,
    /// Total genes of a state running this skill (sum over `params`).
    pub genes: usize,
    pub reads: Vec<SlotRow>,
    pub writes: Vec<SlotRow>,
    /// The source file that declares it.
    pub file: String,
    pub doc: Option<String>,
}

/// One trained model: its sizes and how well it classifies (`None` when it
/// could not be trained, which is an error reported elsewhere).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModelRow {
    pub name: String,
    /// The source file that declares it.
    pub file: String,
    pub inputs: usize,
    pub classes: usize,
    pub centers: usize,
    pub train_rows: usize,
    pub validation_rows: usize,
    pub seed: u64,
    pub train_accuracy: Option<f64>,
    pub validation_accuracy: Option<f64>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SkillTable {
    pub skills: Vec<SkillRow>,
    /// Every model of the program, in `ModelId` order.
    pub models: Vec<ModelRow>,
}

impl SkillTable {
    /// The skill signatures by `SkillId`, for emitting and drawing automata.
    pub fn signatures(&self) -> Vec<SkillSig> {
        self.skills
            .iter()
            .enumerate()
            .map(|(i, row)| SkillSig {
                id: SkillId(i as u32),
                name: row.name.clone(),
                params: row
                    .params
                    .iter()
                    .map(|p| (p.name.clone(), p.kind.clone()))
                    .collect(),
                wired: row.wired.clone(),
                exits: row.exits.clone(),
            })
            .collect()
    }

    pub fn find(&self, name: &str) -> Option<(SkillId, &SkillRow)> {
        self.skills
            .iter()
            .enumerate()
            .find(|(_, r)| r.name == name)
            .map(|(i, r)| (SkillId(i as u32), r))
    }
}

fn slots(list: &[SlotRow]) -> String {
    if list.is_empty() {
        "-".into()
    } else {
        list.iter()
            .map(|s| format!("{}: {}", s.name, s.ty))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The table as aligned text, one row per skill, with a docs line under documented skills.
pub fn render_table(table: &SkillTable) -> String {
    let header = [
        "skill",
        "origin",
        "outcomes",
        "genes",
        "parameters",
        "reads",
        "writes",
    ]
    .map(String::from);
    let mut rows: Vec<[String; 7]> = vec![header];
    for s in &table.skills {
        let outcomes = s
            .wired
            .iter()
            .cloned()
            .chain(s.exits.iter().map(|e| format!("exit {e}")))
            .collect::<Vec<_>>()
            .join(" | ");
        let params = if s.params.is_empty() {
            "-".into()
        } else {
            s.params
                .iter()
                .map(|p| format!("{}: {} ({} genes)", p.name, p.ty, p.genes))
                .collect::<Vec<_>>()
                .join(", ")
        };
        rows.push([
            s.name.clone(),
            s.origin.as_str().into(),
            outcomes,
            s.genes.to_string(),
            params,
            slots(&s.reads),
            slots(&s.writes),
        ]);
    }
    let widths = column_widths(&rows);
    let mut out = String::new();
    for (i, r) in rows.iter().enumerate() {
        push_aligned(&mut out, r, &widths);
        // Below each skill row (not the header): its doc comment.
        if let Some(doc) = i.checked_sub(1).and_then(|k| table.skills[k].doc.as_ref()) {
            for l in doc.lines() {
                out.push_str(format!("    /// {l}").trim_end());
                out.push('\n');
            }
        }
    }
    if !table.models.is_empty() {
        out.push('\n');
        out.push_str(&render_models(&table.models));
    }
    out
}

fn percent(x: Option<f64>) -> String {
    x.map_or_else(|| "-".into(), |a| format!("{:.1}%", a * 100.0))
}

/// The models as aligned text, after the skills.
fn render_models(models: &[ModelRow]) -> String {
    let header = [
        "model", "inputs", "classes", "centres", "train", "validate", "accuracy",
    ]
    .map(String::from);
    let mut rows: Vec<[String; 7]> = vec![header];
    for m in models {
        rows.push([
            m.name.clone(),
            m.inputs.to_string(),
            m.classes.to_string(),
            m.centers.to_string(),
            format!("{} rows", m.train_rows),
            format!("{} rows", m.validation_rows),
            format!(
                "{} train, {} validation",
                percent(m.train_accuracy),
                percent(m.validation_accuracy)
            ),
        ]);
    }
    let widths = column_widths(&rows);
    let mut out = String::new();
    for r in &rows {
        push_aligned(&mut out, r, &widths);
    }
    out
}

/// The widest cell of each column, in characters.
fn column_widths(rows: &[[String; 7]]) -> [usize; 7] {
    let mut widths = [0usize; 7];
    for r in rows {
        for (w, c) in widths.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    widths
}

/// One row, its cells padded to the column widths, two spaces apart.
fn push_aligned(out: &mut String, row: &[String; 7], widths: &[usize; 7]) {
    let line: Vec<String> = row
        .iter()
        .zip(widths)
        .map(|(c, &w)| format!("{c:<w$}"))
        .collect();
    out.push_str(line.join("  ").trim_end());
    out.push('\n');
}

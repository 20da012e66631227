//! Skill parameter kinds and the one map between a parameter's genes (what
//! the search mutates, each in [0, 1]) and its values in declared units (what
//! a state holds, the simulation runs and the emitted file shows).
//!
//! A parameter takes as many values as genes, one `f64` each: a real its
//! number, an int its integer, a bool 0 or 1, a choice the index of its
//! variant. The map is applied once, where a genome becomes an automaton
//! ([`ParamKind::decode`]); the inverse ([`ParamKind::encode`]) seeds a
//! genome from a file and reads back exactly the values it was given.

use serde::{Deserialize, Serialize};

/// How a skill parameter's genes become the values its body reads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ParamKind {
    /// `real in lo..hi` (len 1) or `real[len] in lo..hi`: value = lo + gene * (hi - lo).
    Real { len: u32, lo: f64, hi: f64 },
    /// The recurrent network of the paper; genes laid out as in
    /// `original-system.md` §4: rows `inputs..n` of W row-major, then biases;
    /// each weight and bias = lo + gene * (hi - lo).
    Ctrnn {
        inputs: u32,
        outputs: u32,
        hidden: u32,
        lo: f64,
        hi: f64,
    },
    /// `int in lo..hi`, both ends included: the gene's bin among the
    /// `hi - lo + 1` equal bins of [0, 1].
    Int { lo: i64, hi: i64 },
    /// `bool`: the bin among two (false, true).
    Bool,
    /// A parameter of an enum type: the bin among its variants (declaration order).
    Choice { name: String, variants: Vec<String> },
}

/// One parameter value in units, as a reader sees it.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    /// `real[N]` values, or a network's weights then biases.
    Reals(Vec<f64>),
    Int(i64),
    Bool(bool),
    /// The variant's name.
    Choice(String),
}

impl std::fmt::Display for Value {
    /// As the emitted file writes it: shortest round-trip reals.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Real(v) => f.write_str(&real_text(*v)),
            Value::Reals(vs) => {
                let parts: Vec<String> = vs.iter().map(|v| real_text(*v)).collect();
                write!(f, "[{}]", parts.join(", "))
            }
            Value::Int(i) => write!(f, "{i}"),
            Value::Bool(b) => write!(f, "{b}"),
            Value::Choice(name) => f.write_str(name),
        }
    }
}

/// Shortest text that reads back to the same `f64`, always with a decimal point.
pub fn real_text(value: f64) -> String {
    let text = format!("{value}");
    if text.contains('.') || text.contains('e') || text.contains("inf") || text.contains("NaN") {
        text
    } else {
        format!("{text}.0")
    }
}

impl ParamKind {
    pub fn n_genes(&self) -> usize {
        match self {
            ParamKind::Real { len, .. } => *len as usize,
            ParamKind::Ctrnn {
                inputs,
                outputs,
                hidden,
                ..
            } => {
                let n = (inputs + outputs + hidden) as usize;
                (n - *inputs as usize) * n + (outputs + hidden) as usize
            }
            ParamKind::Int { .. } | ParamKind::Bool | ParamKind::Choice { .. } => 1,
        }
    }

    /// For a discrete kind, how many values its one gene can take; `None` for reals.
    pub fn levels(&self) -> Option<u64> {
        match self {
            ParamKind::Real { .. } | ParamKind::Ctrnn { .. } => None,
            ParamKind::Int { lo, hi } => Some(hi.abs_diff(*lo).saturating_add(1)),
            ParamKind::Bool => Some(2),
            ParamKind::Choice { variants, .. } => Some(variants.len().max(1) as u64),
        }
    }

    /// The real range the genes are mapped onto.
    fn real_range(&self) -> Option<(f64, f64)> {
        match *self {
            ParamKind::Real { lo, hi, .. } | ParamKind::Ctrnn { lo, hi, .. } => Some((lo, hi)),
            _ => None,
        }
    }

    /// The values of genes, one per gene (`genes.len()` should be [`Self::n_genes`]).
    pub fn decode(&self, genes: &[f64]) -> Vec<f64> {
        match (self.real_range(), self.levels()) {
            (Some((lo, hi)), _) => genes.iter().map(|g| lo + g * (hi - lo)).collect(),
            (None, Some(n)) => {
                let lo = match self {
                    ParamKind::Int { lo, .. } => *lo as f64,
                    _ => 0.0,
                };
                genes.iter().map(|&g| lo + bin(g, n) as f64).collect()
            }
            (None, None) => Vec::new(),
        }
    }

    /// Genes whose [`Self::decode`] gives back `values` exactly where a gene
    /// can (each real value within the range reads back bit for bit: the
    /// gene is nudged by ulps until it does); discrete genes are the centre
    /// of their value's bin.
    pub fn encode(&self, values: &[f64]) -> Vec<f64> {
        match (self.real_range(), self.levels()) {
            (Some((lo, hi)), _) => values.iter().map(|&v| real_gene(v, lo, hi)).collect(),
            (None, Some(n)) => {
                let lo = match self {
                    ParamKind::Int { lo, .. } => *lo as f64,
                    _ => 0.0,
                };
                values
                    .iter()
                    .map(|&v| centre(((v - lo).max(0.0) as u64).min(n - 1), n))
                    .collect()
            }
            (None, None) => Vec::new(),
        }
    }

    /// The smallest and largest value a gene in [0, 1] decodes to, for a
    /// real kind: the declared range, widened by the rounding of
    /// `lo + 1.0 * (hi - lo)` (which can pass `hi` by an ulp).
    pub fn real_bounds(&self) -> Option<(f64, f64)> {
        let (lo, hi) = self.real_range()?;
        let top = lo + (hi - lo);
        Some((lo.min(top), hi.max(top)))
    }

    /// Whether `value` is one this kind can hold (in range, of its kind).
    pub fn admits(&self, value: f64) -> bool {
        if !value.is_finite() {
            return false;
        }
        match self {
            ParamKind::Real { .. } | ParamKind::Ctrnn { .. } => self
                .real_bounds()
                .is_some_and(|(lo, hi)| (lo..=hi).contains(&value)),
            ParamKind::Int { lo, hi } => {
                value.fract() == 0.0 && (*lo as f64..=*hi as f64).contains(&value)
            }
            ParamKind::Bool => value == 0.0 || value == 1.0,
            ParamKind::Choice { variants, .. } => {
                value.fract() == 0.0 && value >= 0.0 && (value as usize) < variants.len()
            }
        }
    }

    /// The value of one parameter from its run of values.
    pub fn value(&self, values: &[f64]) -> Value {
        let first = values.first().copied().unwrap_or(0.0);
        match self {
            ParamKind::Real { len: 1, .. } => Value::Real(first),
            ParamKind::Real { .. } | ParamKind::Ctrnn { .. } => Value::Reals(values.to_vec()),
            ParamKind::Int { .. } => Value::Int(first as i64),
            ParamKind::Bool => Value::Bool(first != 0.0),
            ParamKind::Choice { variants, .. } => Value::Choice(
                variants
                    .get(first.max(0.0) as usize)
                    .cloned()
                    .unwrap_or_default(),
            ),
        }
    }

    /// How the kind is written in a declaration (`real in 0.0..0.8`, `int in 1..4`).
    pub fn describe(&self) -> String {
        match self {
            ParamKind::Real { len: 1, lo, hi } => {
                format!("real in {}..{}", real_text(*lo), real_text(*hi))
            }
            ParamKind::Real { len, lo, hi } => {
                format!("real[{len}] in {}..{}", real_text(*lo), real_text(*hi))
            }
            ParamKind::Ctrnn {
                inputs,
                outputs,
                hidden,
                lo,
                hi,
            } => format!(
                "ctrnn(inputs: {inputs}, outputs: {outputs}, hidden: {hidden}, weights: {}..{})",
                real_text(*lo),
                real_text(*hi)
            ),
            ParamKind::Int { lo, hi } => format!("int in {lo}..{hi}"),
            ParamKind::Bool => "bool".into(),
            ParamKind::Choice { name, .. } => name.clone(),
        }
    }
}

/// The bin of gene `g` among `n` equal bins of [0, 1] (1.0 in the last).
pub fn bin(g: f64, n: u64) -> u64 {
    let k = (g.clamp(0.0, 1.0) * n as f64).floor();
    (k as u64).min(n.saturating_sub(1))
}

/// The centre of bin `k` of `n`: the canonical gene of a discrete value.
pub fn centre(k: u64, n: u64) -> f64 {
    (k as f64 + 0.5) / n.max(1) as f64
}

/// The gene in [0, 1] whose `lo + g * (hi - lo)` is `v`, when one exists.
fn real_gene(v: f64, lo: f64, hi: f64) -> f64 {
    let width = hi - lo;
    if width == 0.0 || !v.is_finite() {
        return 0.0;
    }
    let mut g = ((v - lo) / width).clamp(0.0, 1.0);
    // The division rounds: step g by ulps towards the value (a few at most).
    for _ in 0..8 {
        let back = lo + g * width;
        if back == v {
            break;
        }
        let next = if back < v { g.next_up() } else { g.next_down() };
        if !(0.0..=1.0).contains(&next) {
            break;
        }
        g = next;
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reals_round_trip_and_read_as_reals() {
        for g in [0.0, 1.0, 0.1, 0.123456789012345, 1e-7, 0.5 + f64::EPSILON] {
            let text = real_text(g);
            assert!(text.contains('.') || text.contains('e'), "{text}");
            assert_eq!(text.parse::<f64>().ok(), Some(g));
        }
    }

    #[test]
    fn real_values_encode_back_exactly() {
        let k = ParamKind::Real {
            len: 1,
            lo: -0.1,
            hi: 0.8,
        };
        for i in 0..=1000 {
            let g = f64::from(i) / 1000.0;
            let v = k.decode(&[g]);
            assert!(k.admits(v[0]), "{v:?}");
            assert_eq!(k.decode(&k.encode(&v)), v);
        }
    }

    #[test]
    fn discrete_genes_fall_in_bins() {
        let k = ParamKind::Int { lo: -1, hi: 2 };
        assert_eq!(
            k.decode(&[0.0, 0.24, 0.25, 0.99, 1.0]),
            [-1.0, -1.0, 0.0, 2.0, 2.0]
        );
        assert_eq!(k.encode(&[-1.0, 2.0]), [0.125, 0.875]);
        assert!(k.admits(2.0) && !k.admits(2.5) && !k.admits(3.0));
        assert_eq!(ParamKind::Bool.decode(&[0.3, 0.7]), [0.0, 1.0]);
    }
}

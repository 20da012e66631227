//! Automata: an `fsa` item turned into the automaton model with every
//! automaton check (`check_fsa`, `from_syntax`), and cycles of automata running each other.
//!
//! Skills are found through the skill table (the caller resolves names in the
//! item's file); states keep their source order, and a state's name is kept
//! only when it does not read back as `{Skill}_{number}`.

use super::limits::{self, MAX_NESTING};
use super::resolve::{self, Checker, ItemRef};
use super::CheckedFsa;
use crate::check::suggest;
use crate::check::table::{ParamRow, SkillTable};
use crate::diag::{Code, Diagnostic};
use crate::fsa::{format, Fsa, ParamKind, SkillId, State, Target};
use crate::source::Span;
use crate::syntax::ast;
use std::collections::{HashMap, HashSet};

/// Whether an item can be a trial's score: a `reward` or a `cost`, not a `metric`.
pub(super) fn scores(i: &ast::Item) -> bool {
    matches!(i, ast::Item::Reward(r) if r.kind != ast::RewardKind::Metric)
}

impl<'f> Checker<'f> {
    pub(super) fn check_fsa(
        &mut self,
        r: ItemRef,
        item: &'f ast::FsaItem,
        table: &SkillTable,
        index: &HashMap<ItemRef, SkillId>,
        own: SkillId,
    ) -> Option<CheckedFsa> {
        let file = r.file;
        let genes = self.reads_genes(file, table, index);
        let mut resolve = |ident: &ast::Ident| -> Option<SkillId> {
            let t = self.expect_item(file, ident, "skill", |i| {
                matches!(i, ast::Item::Skill(_) | ast::Item::Fsa(_))
            });
            let t = t?;
            if t == r {
                let d = Diagnostic::new(
                    Code::RecursiveAutomaton,
                    format!("automaton `{}` uses itself as a state", ident.name),
                )
                .at(ident.span, "used inside itself")
                .with_help("an automaton can use other automata as skills, not itself");
                self.report(d);
                return None;
            }
            index.get(&t).copied()
        };
        let mut edits = Vec::new();
        let (fsa, diags) = from_syntax(item, table, &mut resolve, genes.then_some(&mut edits));
        self.diags.extend(diags);
        self.upgrade.extend(edits);
        let limit = item.limit.as_ref().and_then(parse_limit);
        let reward = match &item.reward {
            Some(name) => {
                let rr = self.expect_item(file, name, "reward", scores)?;
                Some(self.reward_ids[&rr])
            }
            None => None,
        };
        let exits: Vec<&str> = item.outcomes.iter().map(|o| o.name.as_str()).collect();
        let success = self.success_exits(&item.success, &exits, "the automaton's exits");
        Some(CheckedFsa {
            fsa: fsa?,
            skill: own,
            limit,
            reward,
            success,
            span: item.span,
        })
    }

    /// Whether the state values of `file` are genes (format 1, the layout
    /// before values in units), decided once per file and reported once
    /// (E0421, naming `fsac upgrade`). Its header's `fsac format N` says so;
    /// a file without one holds genes when it gives a list for a scalar
    /// `real` (format 1 wrote every parameter as a list), or when it is an
    /// evolved file (`// Evolved by fsac from`) whose list values all lie in
    /// [0, 1] though some of their ranges reach beyond, and no `real` is a
    /// bare number (as units write it).
    fn reads_genes(
        &mut self,
        file: usize,
        table: &SkillTable,
        index: &HashMap<ItemRef, SkillId>,
    ) -> bool {
        if let Some(&genes) = self.gene_files.get(&file) {
            return genes;
        }
        let f = &self.files[file];
        let header = format::read(&f.text);
        let source = f.id;
        let line_span = |r: &std::ops::Range<usize>| Span::new(source, r.start, r.end);
        // Every state argument of the file's automata with its parameter.
        let mut args: Vec<(&ast::Arg, &ParamRow)> = Vec::new();
        for item in &f.ast.items {
            let ast::Item::Fsa(fi) = item else { continue };
            for s in &fi.states {
                let row = self.scopes[file]
                    .names
                    .get(&s.skill.name)
                    .and_then(|(t, _)| index.get(t))
                    .and_then(|id| table.skills.get(id.0 as usize));
                let Some(row) = row else { continue };
                for a in &s.args {
                    let p = a
                        .name
                        .as_ref()
                        .and_then(|n| row.params.iter().find(|p| p.name == n.name));
                    if let Some(p) = p {
                        args.push((a, p));
                    }
                }
            }
        }
        let scalar = |p: &ParamRow| matches!(p.kind, ParamKind::Real { len: 1, .. });
        let listed = |a: &ast::Arg| matches!(a.value.kind, ast::ExprKind::Vector(_));
        // Format 1 wrote every parameter as a list: a file that also gives a
        // bare number for a `real` is not in it (its lists are mistakes, E0421).
        let bare_real = args.iter().any(|(a, p)| scalar(p) && !listed(a));
        let scalar_list = args
            .iter()
            .find(|(a, p)| scalar(p) && listed(a))
            .filter(|_| !bare_real);
        let genes_why = match &header.format {
            Some((n, _)) if *n == format::CURRENT => None,
            Some((n, range)) if *n == format::GENES => Some((
                line_span(range),
                "the header says format 1: genes".to_string(),
            )),
            Some((n, range)) => {
                let d = Diagnostic::new(
                    Code::UnknownFileFormat,
                    format!("this file is in format {n}, which this fsac does not read (it reads formats {} and {})", format::GENES, format::CURRENT),
                )
                .at(line_span(range), "the file's format")
                .with_help("a newer fsac wrote it: read it with that version, or evolve it again with this one");
                self.report(d);
                None
            }
            None => match scalar_list {
                Some((a, p)) => Some((
                    a.value.span,
                    format!("`{}` is `{}`: a list for it is a gene list", p.name, p.ty),
                )),
                None if header.evolved => {
                    let lists: Vec<_> = args
                        .iter()
                        .filter(|(_, p)| {
                            matches!(p.kind, ParamKind::Real { len, .. } if len > 1)
                                || matches!(p.kind, ParamKind::Ctrnn { .. })
                        })
                        .collect();
                    let wide = |p: &ParamRow| {
                        p.kind
                            .real_bounds()
                            .is_some_and(|(lo, hi)| lo < 0.0 || hi > 1.0)
                    };
                    let unit = |a: &ast::Arg| match &a.value.kind {
                        ast::ExprKind::Vector(es) => es.iter().all(|e| {
                            crate::check::signed_number(e)
                                .is_some_and(|(_, v)| (0.0..=1.0).contains(&v))
                        }),
                        _ => false,
                    };
                    // Values in units that all fall in [0, 1] by chance: at
                    // most one chance in 2^8 when eight of them could fall outside.
                    let width = |a: &ast::Arg| match &a.value.kind {
                        ast::ExprKind::Vector(es) => es.len(),
                        _ => 0,
                    };
                    let evidence = lists
                        .iter()
                        .filter(|(_, p)| wide(p))
                        .map(|(a, _)| width(a))
                        .sum::<usize>()
                        >= 8;
                    (evidence && !bare_real && lists.iter().all(|(a, _)| unit(a)))
                        .then(|| lists.first().map(|(a, p)| (a.value.span, format!("every value of this evolved file lies in [0, 1], though `{}` is `{}`: these are genes", p.name, p.ty))))
                        .flatten()
                }
                None => None,
            },
        };
        let genes = genes_why.is_some();
        if let Some((span, why)) = genes_why {
            let name = &self.files[file].name;
            let d = Diagnostic::new(
                Code::WrongValueKind,
                format!("`{name}` holds genes in [0, 1], the format of files written before values in units"),
            )
            .at(span, why)
            .with_help(format!(
                "`fsac upgrade {name}` rewrites it in units (each gene g becomes LO + g × (HI − LO) of its parameter's range)"
            ))
            .with_note("read as values, its genes would silently mean other numbers");
            self.report(d);
        }
        self.gene_files.insert(file, genes);
        genes
    }

    /// At most `ir::MAX_METRICS` metrics in one program (E0561, at the first one past it).
    pub(super) fn check_metric_count(&mut self, rewards: &[crate::check::ir::Reward]) {
        use crate::check::ir::MAX_METRICS;
        let Some(extra) = rewards
            .iter()
            .filter(|r| r.role.is_metric())
            .nth(MAX_METRICS)
        else {
            return;
        };
        let d = Diagnostic::new(
            Code::TooManyMetrics,
            format!("more than {MAX_METRICS} metrics in one program"),
        )
        .at(extra.span, "one too many")
        .with_help(format!(
            "fsac reports at most {MAX_METRICS} metrics (those of every file the automaton's check reads): drop some, or move them to a file of their own"
        ));
        self.report(d);
    }

    /// The names of a `success` line or setting, each one of `exits`
    /// (E0460 for any other, which is left out).
    pub(super) fn success_exits(
        &mut self,
        names: &[ast::Ident],
        exits: &[&str],
        whose: &str,
    ) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for n in names {
            if exits.contains(&n.name.as_str()) {
                if !out.contains(&n.name) {
                    out.push(n.name.clone());
                }
                continue;
            }
            let d = Diagnostic::new(
                Code::UnknownSuccessExit,
                format!(
                    "`{}` is not an exit here, so it cannot count as success",
                    n.name
                ),
            )
            .at(n.span, "not an exit")
            .with_help(format!("name one of {whose}: {}", exits.join(", ")));
            self.report(d);
        }
        out
    }

    /// The automata that the states of automaton `r` run (itself excluded),
    /// with the span of the state's skill name.
    fn fsa_uses(&self, r: ItemRef) -> Vec<(ItemRef, Span)> {
        let ast::Item::Fsa(f) = self.item(r) else {
            return Vec::new();
        };
        f.states
            .iter()
            .filter_map(|s| {
                self.scopes[r.file]
                    .names
                    .get(&s.skill.name)
                    .map(|(t, _)| (*t, s.skill.span))
            })
            .filter(|(t, _)| *t != r && matches!(self.item(*t), ast::Item::Fsa(_)))
            .collect()
    }

    /// Automata that run each other in a cycle would never end (an automaton
    /// using itself is reported by `check_fsa`).
    pub(super) fn check_nesting(&mut self, list: &[ItemRef]) {
        // Depth-first search from every automaton, in list order; a path back to the start is a cycle.
        let mut reported: Vec<ItemRef> = Vec::new();
        for &start in list {
            if reported.contains(&start) || !matches!(self.item(start), ast::Item::Fsa(_)) {
                continue;
            }
            let mut stack: Vec<(ItemRef, Vec<ItemRef>)> = vec![(start, vec![start])];
            let mut seen: Vec<ItemRef> = Vec::new();
            while let Some((at, path)) = stack.pop() {
                for (next, span) in self.fsa_uses(at) {
                    if next == start {
                        let mut names: Vec<String> = path
                            .iter()
                            .filter_map(|r| resolve::item_name(self.item(*r)))
                            .map(|n| format!("`{}`", n.name))
                            .collect();
                        names.push(names[0].clone());
                        let d = Diagnostic::new(
                            Code::RecursiveAutomaton,
                            format!("automata run each other in a cycle: {}", names.join(" -> ")),
                        )
                        .at(span, "this state closes the cycle")
                        .with_help("an automaton cannot run itself, directly or through others");
                        self.report(d);
                        reported.extend(path.iter().copied());
                        stack.clear();
                        break;
                    }
                    if !seen.contains(&next) {
                        seen.push(next);
                        let mut longer = path.clone();
                        longer.push(next);
                        stack.push((next, longer));
                    }
                }
            }
        }
        self.check_depth(list);
    }

    /// The interpreter runs automata at most `MAX_NESTING` levels below the
    /// top one, and how deep an automaton nests is known here: report it
    /// now rather than as a fault in every trial. Each automaton's depth is
    /// kept in `fsa_depths` (for `evolve`, whose automaton adds a level).
    fn check_depth(&mut self, list: &[ItemRef]) {
        // Depth, and the state through which it is reached, for each automaton;
        // post-order without recursion, so a long chain cannot overflow the stack.
        let mut depth: HashMap<ItemRef, (u32, Option<(ItemRef, Span)>)> = HashMap::new();
        let mut open: HashSet<ItemRef> = HashSet::new();
        for &start in list {
            if !matches!(self.item(start), ast::Item::Fsa(_)) {
                continue;
            }
            let mut stack = vec![(start, false)];
            while let Some((at, done)) = stack.pop() {
                if done {
                    // A child without a depth closes a cycle (reported above): it adds nothing.
                    let deepest = self
                        .fsa_uses(at)
                        .into_iter()
                        .filter_map(|(next, span)| depth.get(&next).map(|d| (d.0 + 1, next, span)))
                        .max_by_key(|(d, ..)| *d);
                    let entry =
                        deepest.map_or((0, None), |(d, next, span)| (d, Some((next, span))));
                    depth.insert(at, entry);
                    open.remove(&at);
                    continue;
                }
                if depth.contains_key(&at) || !open.insert(at) {
                    continue;
                }
                stack.push((at, true));
                for (next, _) in self.fsa_uses(at) {
                    if !depth.contains_key(&next) && !open.contains(&next) {
                        stack.push((next, false));
                    }
                }
            }
        }
        // Every automaton too deep contains one exactly one level too deep:
        // that one is reported, those around it depend on it.
        for &r in list {
            let Some(&(d, Some((next, span)))) = depth.get(&r) else {
                continue;
            };
            if d != MAX_NESTING + 1 {
                continue;
            }
            let name = |c: &Self, r: ItemRef| {
                resolve::item_name(c.item(r)).map_or_else(String::new, |n| n.name.clone())
            };
            let (this, inner) = (name(self, r), name(self, next));
            let diag = Diagnostic::new(
                Code::AutomataTooDeep,
                format!(
                    "automaton `{this}` runs automata nested {d} deep, more than {MAX_NESTING}"
                ),
            )
            .at(span, format!("`{inner}` runs automata {} deep", d - 1))
            .with_help("run the innermost automaton's states directly in the one above it");
            self.report(diag);
        }
        // Into another map: the order cannot matter.
        self.fsa_depths = depth.into_iter().map(|(r, (d, _))| (r, d)).collect();
    }
}

/// `limit N`: a whole number from 1 to the `max_transitions` setting's bound.
fn parse_limit(n: &ast::Num) -> Option<u32> {
    n.text
        .parse::<u32>()
        .ok()
        .filter(|n| (1..=limits::max_limit()).contains(n))
}

/// The number in a state name `{skill}_{number}`, written canonically (no leading zeros).
fn numbered(state: &str, skill: &str) -> Option<u32> {
    let digits = state.strip_prefix(skill)?.strip_prefix('_')?;
    let n: u32 = digits.parse().ok()?;
    (n.to_string() == digits).then_some(n)
}

fn list(names: &[String]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The values of one state argument, in the parameter's units: a number
/// for `real in lo..hi` (the old one-element list `[x]` too), a list of
/// numbers for `real[N]` and `ctrnn`, an integer for `int`, `true`/`false`
/// for `bool`, a variant name for an enum (bare or as `Side.left`). Each
/// value must lie in the declared range: the range the search maps genes onto.
fn values(
    arg: &ast::Arg,
    row: &ParamRow,
    param: &str,
    diags: &mut Vec<Diagnostic>,
    edits: Option<&mut Vec<(Span, String)>>,
) -> Option<Vec<f64>> {
    let (kind, ty) = (&row.kind, row.ty.as_str());
    let e = &arg.value;
    if kind.n_genes() == 0 {
        // A parameter whose declaration was reported takes nothing here.
        return Some(Vec::new());
    }
    if let (Some(edits), true) = (edits, kind.real_bounds().is_some()) {
        return genes(e, kind, param, diags, edits);
    }
    let one = |v: Option<f64>, diags: &mut Vec<Diagnostic>| {
        v.map(|v| vec![v])
            .filter(|v| in_range(kind, ty, v[0], e.span, diags))
    };
    match kind {
        ParamKind::Real { len: 1, .. } => match &e.kind {
            ast::ExprKind::Vector(elems) => {
                let first = elems.first().map_or_else(
                    || "0.5".to_string(),
                    |x| {
                        crate::check::signed_number(x).map_or_else(|| "0.5".to_string(), |(t, _)| t)
                    },
                );
                diags.push(
                    Diagnostic::new(
                        Code::WrongValueKind,
                        format!("`{param}` is `{ty}`; a list is not one of its values"),
                    )
                    .at(e.span, "a list for a single number")
                    .with_help(format!("write the number: `{param}: {first}`")),
                );
                None
            }
            _ => match crate::check::signed_number(e) {
                Some((_, v)) => one(Some(v), diags),
                None => one(wrong_kind(e, kind, ty, param, diags), diags),
            },
        },
        ParamKind::Real { len, .. } => match &e.kind {
            ast::ExprKind::Vector(elems) => {
                reals(elems, kind, ty, *len as usize, param, e.span, diags)
            }
            _ => not_a_list(e, kind, ty, param, diags),
        },
        ParamKind::Ctrnn { .. } => match &e.kind {
            ast::ExprKind::Vector(elems) => {
                reals(elems, kind, ty, kind.n_genes(), param, e.span, diags)
            }
            _ => not_a_list(e, kind, ty, param, diags),
        },
        ParamKind::Int { .. } => match crate::check::signed_number(e) {
            Some((_, v)) if v.fract() == 0.0 || !v.is_finite() => one(Some(v), diags),
            _ => one(wrong_kind(e, kind, ty, param, diags), diags),
        },
        ParamKind::Bool => match &e.kind {
            ast::ExprKind::Bool(b) => Some(vec![f64::from(u8::from(*b))]),
            _ => one(wrong_kind(e, kind, ty, param, diags), diags),
        },
        ParamKind::Choice { name, variants } => {
            let variant = match &e.kind {
                ast::ExprKind::Name(v) => Some(v),
                ast::ExprKind::Field { expr, name: v } => match &expr.kind {
                    ast::ExprKind::Name(t) if t.name == *name => Some(v),
                    _ => None,
                },
                _ => None,
            };
            let Some(v) = variant else {
                return one(wrong_kind(e, kind, ty, param, diags), diags);
            };
            if let Some(i) = variants.iter().position(|x| *x == v.name) {
                return Some(vec![i as f64]);
            }
            let mut d = Diagnostic::new(
                Code::WrongValueKind,
                format!("`{name}` has no variant `{}`", v.name),
            )
            .at(v.span, "not a variant");
            d = match suggest::did_you_mean(&v.name, variants.iter().map(String::as_str)) {
                Some(h) => d.with_help(h),
                None => d.with_help(format!("`{param}` is one of {}", list(variants))),
            };
            diags.push(d);
            None
        }
    }
}

/// A real or network parameter's genes (format 1): a list of them (a
/// bare number for a scalar too), each in [0, 1]; their values in units,
/// with the text that replaces `e` in the upgraded file.
fn genes(
    e: &ast::Expr,
    kind: &ParamKind,
    param: &str,
    diags: &mut Vec<Diagnostic>,
    edits: &mut Vec<(Span, String)>,
) -> Option<Vec<f64>> {
    let elems = match &e.kind {
        ast::ExprKind::Vector(elems) => elems.iter().collect::<Vec<_>>(),
        _ => vec![e],
    };
    let mut gs = Vec::with_capacity(elems.len());
    for x in elems {
        match crate::check::signed_number(x) {
            Some((_, g)) if (0.0..=1.0).contains(&g) => gs.push(g),
            found => {
                diags.push(
                    Diagnostic::new(Code::GeneOutOfRange, match found {
                        Some((t, _)) => format!("gene {t} of `{param}` is outside [0, 1]"),
                        None => format!("the genes of `{param}` must be plain numbers"),
                    })
                    .at(x.span, "not a gene in [0, 1]")
                    .with_help("a file in the gene format holds genes in [0, 1]; bring it into [0, 1] before `fsac upgrade`"),
                );
                return None;
            }
        }
    }
    if gs.len() != kind.n_genes() {
        diags.push(
            Diagnostic::new(
                Code::GeneCount,
                format!(
                    "`{param}` takes {} genes, found {}",
                    kind.n_genes(),
                    gs.len()
                ),
            )
            .at(e.span, format!("expected {} genes", kind.n_genes())),
        );
        return None;
    }
    let values = kind.decode(&gs);
    edits.push((e.span, kind.value(&values).to_string()));
    Some(values)
}

/// A list of `want` numbers, each in range.
#[allow(clippy::too_many_arguments)] // the parameter's facts, each used in a message
fn reals(
    elems: &[ast::Expr],
    kind: &ParamKind,
    ty: &str,
    want: usize,
    param: &str,
    span: Span,
    diags: &mut Vec<Diagnostic>,
) -> Option<Vec<f64>> {
    let mut out = Vec::new();
    let mut ok = true;
    for e in elems {
        match crate::check::signed_number(e) {
            Some((_, v)) if in_range(kind, ty, v, e.span, diags) => out.push(v),
            Some(_) => ok = false,
            None => {
                diags.push(
                    Diagnostic::new(
                        Code::NotAGeneList,
                        format!("the values of `{param}` must be plain numbers"),
                    )
                    .at(e.span, "not a number")
                    .with_help(format!("`{param}` is `{ty}`")),
                );
                ok = false;
            }
        }
    }
    if ok && out.len() != want {
        diags.push(
            Diagnostic::new(
                Code::GeneCount,
                format!("`{param}` takes {want} values, found {}", out.len()),
            )
            .at(span, format!("expected {want} values"))
            .with_help(format!("`{param}` is `{ty}`")),
        );
        ok = false;
    }
    ok.then_some(out)
}

/// Whether `v` lies in the kind's range; reports it when not.
fn in_range(kind: &ParamKind, ty: &str, v: f64, span: Span, diags: &mut Vec<Diagnostic>) -> bool {
    if kind.admits(v) {
        return true;
    }
    let what = match kind {
        ParamKind::Ctrnn { lo, hi, .. } => format!("the network's `weights: {lo}..{hi}`"),
        _ => format!("`{ty}`"),
    };
    diags.push(
        Diagnostic::new(
            Code::ParamValueOutOfRange,
            format!("value {v} is outside {what}"),
        )
        .at(span, "out of range")
        .with_help(
            "state arguments are values in the parameter's units, within its declared range \
             (the range evolution maps its genes onto)",
        ),
    );
    false
}

/// Reports a value of the wrong kind for the parameter; always `None`.
fn wrong_kind(
    e: &ast::Expr,
    kind: &ParamKind,
    ty: &str,
    param: &str,
    diags: &mut Vec<Diagnostic>,
) -> Option<f64> {
    let example = match kind {
        ParamKind::Int { lo, .. } => format!("an integer such as `{param}: {lo}`"),
        ParamKind::Bool => format!("`{param}: true` or `{param}: false`"),
        ParamKind::Choice { variants, .. } => format!(
            "a variant name such as `{param}: {}`",
            variants.first().map_or("?", String::as_str)
        ),
        _ => format!("a number such as `{param}: 0.5`"),
    };
    diags.push(
        Diagnostic::new(
            Code::WrongValueKind,
            format!("`{param}` is `{ty}`; this value is not one"),
        )
        .at(e.span, "wrong kind of value")
        .with_help(format!("write {example}")),
    );
    None
}

fn not_a_list(
    e: &ast::Expr,
    kind: &ParamKind,
    ty: &str,
    param: &str,
    diags: &mut Vec<Diagnostic>,
) -> Option<Vec<f64>> {
    let n = kind.n_genes();
    diags.push(
        Diagnostic::new(
            Code::NotAGeneList,
            format!("the values of `{param}` must be a list of {n} numbers"),
        )
        .at(e.span, "not a list")
        .with_help(format!("`{param}` is `{ty}`; write its values in brackets")),
    );
    None
}

/// Builds the automaton of an `fsa` item. `resolve` maps a state's skill name
/// to its row in `table`, reporting unknown names itself (it returns `None`).
/// The automaton is `None` when any error was found.
/// With `edits`, the file holds genes (format 1): real and network values
/// are read as genes and mapped into units, and each one's text in units is
/// pushed to `edits` (the upgrade).
pub fn from_syntax(
    item: &ast::FsaItem,
    table: &SkillTable,
    resolve: &mut dyn FnMut(&ast::Ident) -> Option<SkillId>,
    mut edits: Option<&mut Vec<(Span, String)>>,
) -> (Option<Fsa>, Vec<Diagnostic>) {
    let mut diags = Vec::new();
    let exits: Vec<String> = item.outcomes.iter().map(|o| o.name.clone()).collect();
    for (i, o) in item.outcomes.iter().enumerate() {
        if item.outcomes[..i].iter().any(|p| p.name == o.name) {
            diags.push(
                Diagnostic::new(
                    Code::DuplicateOutcome,
                    format!("outcome `{}` is declared twice", o.name),
                )
                .at(o.span, "declared again here"),
            );
        }
        if let Some(d) = resolve::reserved_outcome(&o.name, o.span, "exit") {
            diags.push(d);
        }
    }
    let mut index: HashMap<&str, usize> = HashMap::new();
    for (i, s) in item.states.iter().enumerate() {
        if let Some(&first) = index.get(s.name.name.as_str()) {
            diags.push(
                Diagnostic::new(
                    Code::DuplicateDefinition,
                    format!("state `{}` is declared twice", s.name.name),
                )
                .at(s.name.span, "declared again here")
                .with_label(item.states[first].name.span, "first declared here")
                .with_help("give each state its own name"),
            );
        } else {
            index.insert(&s.name.name, i);
        }
    }
    let state_names: Vec<&str> = item.states.iter().map(|s| s.name.name.as_str()).collect();
    let unknown_state = |name: &ast::Ident, what: &str| {
        let mut d = Diagnostic::new(
            Code::UnknownState,
            format!("no state `{}` in automaton `{}`", name.name, item.name.name),
        )
        .at(name.span, what.to_string());
        if let Some(h) = suggest::did_you_mean(&name.name, state_names.iter().copied()) {
            d = d.with_help(h);
        }
        d
    };
    let start = index.get(item.start.name.as_str()).copied();
    if start.is_none() {
        diags.push(unknown_state(&item.start, "the start state"));
    }
    if let Some(limit) = &item.limit {
        if parse_limit(limit).is_none() {
            diags.push(
                Diagnostic::new(
                    Code::BadLimit,
                    format!(
                        "the transition limit must be a whole number from 1 to {}, found `{}`",
                        limits::max_limit(),
                        limit.text
                    ),
                )
                .at(limit.span, "not a limit")
                .with_help("write `limit 30`, or leave it out to use the evolve setting")
                .with_note(
                    "the bound is the one of the `max_transitions` setting: a run keeps every step",
                ),
            );
        }
    }
    let mut states = Vec::new();
    let mut edges: Vec<Vec<usize>> = Vec::new();
    let mut reported_exits: Vec<(SkillId, String)> = Vec::new();
    for s in &item.states {
        let skill = resolve(&s.skill);
        let mut next_edges = Vec::new();
        let Some(skill) = skill else {
            // Still follow the transitions so reachability is not misreported.
            for t in &s.transitions {
                if let ast::Target::State(n) = &t.target {
                    next_edges.extend(index.get(n.name.as_str()));
                }
            }
            edges.push(next_edges);
            continue;
        };
        let Some(row) = table.skills.get(skill.0 as usize) else {
            edges.push(next_edges);
            continue;
        };
        // Values, one argument per parameter, by name.
        let mut given: Vec<Option<Vec<f64>>> = vec![None; row.params.len()];
        let mut seen: Vec<Option<&ast::Arg>> = vec![None; row.params.len()];
        for a in &s.args {
            let Some(name) = &a.name else {
                diags.push(
                    Diagnostic::new(
                        Code::NotAGeneList,
                        "state arguments name the parameter they set",
                    )
                    .at(a.span, "unnamed argument")
                    .with_help(format!(
                        "write `param: value`; `{}` has {}",
                        row.name,
                        if row.params.is_empty() {
                            "no parameters".into()
                        } else {
                            list(
                                &row.params
                                    .iter()
                                    .map(|p| p.name.clone())
                                    .collect::<Vec<_>>(),
                            )
                        }
                    )),
                );
                continue;
            };
            let Some(p) = row.params.iter().position(|p| p.name == name.name) else {
                let mut d = Diagnostic::new(
                    Code::UnknownGeneParam,
                    format!("skill `{}` has no parameter `{}`", row.name, name.name),
                )
                .at(name.span, "unknown parameter");
                d = match suggest::did_you_mean(
                    &name.name,
                    row.params.iter().map(|p| p.name.as_str()),
                ) {
                    Some(h) => d.with_help(h),
                    None if row.params.is_empty() => d.with_help(format!(
                        "`{}` takes no parameters; drop the argument",
                        row.name
                    )),
                    None => d.with_note(format!(
                        "its parameters are {}",
                        list(
                            &row.params
                                .iter()
                                .map(|p| p.name.clone())
                                .collect::<Vec<_>>()
                        )
                    )),
                };
                diags.push(d);
                continue;
            };
            if seen[p].is_some() {
                diags.push(
                    Diagnostic::new(
                        Code::DuplicateArg,
                        format!("parameter `{}` is given twice", name.name),
                    )
                    .at(name.span, "given again here"),
                );
                continue;
            }
            seen[p] = Some(a);
            given[p] = values(
                a,
                &row.params[p],
                &name.name,
                &mut diags,
                edits.as_deref_mut(),
            );
        }
        let missing: Vec<String> = row
            .params
            .iter()
            .zip(&seen)
            .filter(|(p, s)| s.is_none() && p.genes > 0)
            .map(|(p, _)| p.name.clone())
            .collect();
        if !missing.is_empty() {
            let example = row
                .params
                .iter()
                .find(|p| missing.contains(&p.name))
                .map_or_else(String::new, |p| p.ty.clone());
            diags.push(
                Diagnostic::new(
                    Code::MissingGenes,
                    format!(
                        "state `{}` gives no value for {}",
                        s.name.name,
                        list(&missing)
                    ),
                )
                .at(s.skill.span, format!("`{}` needs them", row.name))
                .with_help(format!(
                    "add `{}: VALUE`, a value of `{example}`",
                    missing[0]
                )),
            );
        }
        // Exits of the skill end the automaton: it must declare them.
        for e in &row.exits {
            if !exits.contains(e) && !reported_exits.contains(&(skill, e.clone())) {
                reported_exits.push((skill, e.clone()));
                diags.push(
                    Diagnostic::new(
                        Code::UndeclaredSkillExit,
                        format!(
                            "skill `{}` can exit with `{e}`, which automaton `{}` does not declare",
                            row.name, item.name.name
                        ),
                    )
                    .at(s.skill.span, format!("may end the automaton with `{e}`"))
                    .with_label(item.name.span, "the automaton's outcomes are declared here")
                    .with_help(format!(
                        "add `{e}` to the outcomes: `fsa {} -> ... | {e}`",
                        item.name.name
                    )),
                );
            }
        }
        // Transitions: exactly one per wired outcome.
        let mut next: Vec<Option<Target>> = vec![None; row.wired.len()];
        let mut first: Vec<Option<&ast::Transition>> = vec![None; row.wired.len()];
        for t in &s.transitions {
            let Some(k) = row.wired.iter().position(|w| *w == t.outcome.name) else {
                let d = if row.exits.contains(&t.outcome.name) {
                    Diagnostic::new(
                        Code::UnknownTransitionOutcome,
                        format!("`{}` is an exit outcome of `{}`", t.outcome.name, row.name),
                    )
                    .at(t.outcome.span, "this outcome ends the automaton by itself")
                    .with_help("remove the transition")
                } else {
                    let mut d = Diagnostic::new(
                        Code::UnknownTransitionOutcome,
                        format!("skill `{}` has no outcome `{}`", row.name, t.outcome.name),
                    )
                    .at(t.outcome.span, "unknown outcome");
                    d = match suggest::did_you_mean(
                        &t.outcome.name,
                        row.wired.iter().map(String::as_str),
                    ) {
                        Some(h) => d.with_help(h),
                        None => d.with_note(format!("its wired outcomes are {}", list(&row.wired))),
                    };
                    d
                };
                diags.push(d);
                continue;
            };
            if let Some(prev) = first[k] {
                diags.push(
                    Diagnostic::new(
                        Code::DuplicateTransition,
                        format!(
                            "outcome `{}` of state `{}` has two transitions",
                            t.outcome.name, s.name.name
                        ),
                    )
                    .at(t.span, "second transition")
                    .with_label(prev.span, "first transition")
                    .with_help("keep one of them"),
                );
                continue;
            }
            first[k] = Some(t);
            match &t.target {
                ast::Target::State(n) => match index.get(n.name.as_str()) {
                    Some(&i) => {
                        next[k] = Some(Target::State(i as u32));
                        next_edges.push(i);
                    }
                    None => diags.push(unknown_state(n, "no such state")),
                },
                ast::Target::Exit(n) => match exits.iter().position(|e| *e == n.name) {
                    Some(i) => next[k] = Some(Target::Exit(i as u32)),
                    None => {
                        let mut d = Diagnostic::new(
                            Code::UnknownExit,
                            format!("automaton `{}` has no outcome `{}`", item.name.name, n.name),
                        )
                        .at(n.span, "not declared by the automaton")
                        .with_label(item.name.span, "outcomes are declared here");
                        d = match suggest::did_you_mean(&n.name, exits.iter().map(String::as_str)) {
                            Some(h) => d.with_help(h),
                            None => d.with_help(format!(
                                "add it: `fsa {} -> ... | {}`",
                                item.name.name, n.name
                            )),
                        };
                        diags.push(d);
                    }
                },
            }
        }
        let missing: Vec<String> = row
            .wired
            .iter()
            .zip(&first)
            .filter(|(_, f)| f.is_none())
            .map(|(w, _)| w.clone())
            .collect();
        if !missing.is_empty() {
            let lines = missing
                .iter()
                .map(|m| format!("`{m} -> STATE`"))
                .collect::<Vec<_>>()
                .join(", ");
            diags.push(
                Diagnostic::new(
                    Code::MissingTransition,
                    format!(
                        "state `{}` has no transition for {}",
                        s.name.name,
                        list(&missing)
                    ),
                )
                .at(
                    s.name.span,
                    format!("`{}` can end with {}", row.name, list(&missing)),
                )
                .with_help(format!("add {lines} (or `-> exit NAME`)")),
            );
        }
        edges.push(next_edges);
        let number = numbered(&s.name.name, &row.name);
        let values: Vec<f64> = given.into_iter().flatten().flatten().collect();
        states.push(State {
            number: number.unwrap_or(0),
            skill,
            values,
            next: next
                .into_iter()
                .map(|t| t.unwrap_or(Target::Exit(0)))
                .collect(),
            name: if number.is_some() {
                None
            } else {
                Some(s.name.name.clone())
            },
        });
    }
    // Unreachable states, walking from the start.
    if let Some(start) = start {
        let mut seen = vec![false; item.states.len()];
        let mut todo = vec![start];
        while let Some(i) = todo.pop() {
            if std::mem::replace(&mut seen[i], true) {
                continue;
            }
            todo.extend(edges.get(i).into_iter().flatten().copied());
        }
        for (i, s) in item.states.iter().enumerate() {
            if !seen[i] && index.get(s.name.name.as_str()) == Some(&i) {
                diags.push(
                    Diagnostic::new(
                        Code::UnreachableState,
                        format!("state `{}` cannot be reached from the start", s.name.name),
                    )
                    .at(s.name.span, "unreachable")
                    .with_help(format!(
                        "remove it, or add a transition to it; the automaton starts at `{}`",
                        item.start.name
                    )),
                );
            }
        }
    }
    let failed = crate::diag::has_errors(&diags) || states.len() != item.states.len();
    // Names that do not read back as `Skill_N` keep their spelling; give them unused numbers.
    let mut taken: Vec<u32> = states
        .iter()
        .filter(|s| s.name.is_none())
        .map(|s| s.number)
        .collect();
    let mut free = 0u32;
    for s in states.iter_mut().filter(|s| s.name.is_some()) {
        while taken.contains(&free) {
            free += 1;
        }
        s.number = free;
        taken.push(free);
    }
    let fsa = match (failed, start) {
        (false, Some(start)) => Some(Fsa {
            name: item.name.name.clone(),
            exits,
            start: start as u32,
            states,
        }),
        _ => None,
    };
    (fsa, diags)
}

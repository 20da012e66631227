//! Scopes and signatures: what every name of every file refers to, and the
//! types of records, functions, slots, worlds, skills and models.
//!
//! Bodies are not looked at here (see `lower/`); this pass only needs the
//! declarations, so a body can use an item declared after it.

use super::limits::{
    MAX_CENTERS, MAX_FRAME_WIDTH, MAX_NEURONS, MAX_SKILL_GENES, MAX_TRAIN_ROWS, MAX_VALUE_WIDTH,
};
use super::modules::LoadedFile;
use super::suggest;
use super::ty::{Record, RecordId, Ty};
use crate::check::ir::{FieldLayout, FnId, ModelId, OutcomeId, SlotId};
use crate::diag::{Code, Diagnostic};
use crate::fsa::ParamKind;
use crate::source::Span;
use crate::syntax::ast;
use std::collections::{HashMap, HashSet};

/// An item of a loaded file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) struct ItemRef {
    pub file: usize,
    pub item: usize,
}

/// An imported name of a file.
pub(crate) struct Import {
    pub name: String,
    pub span: Span,
}

/// The names a file can refer to: its own items and its imports.
#[derive(Default)]
pub(crate) struct Scope {
    /// Name → item, and the import that brought it (if not the file's own).
    pub names: HashMap<String, (ItemRef, Option<usize>)>,
    /// Names in declaration order, for deterministic suggestions.
    pub order: Vec<String>,
    pub imports: Vec<Import>,
    /// Names a `use` asked for from a file that did not load or did not
    /// parse: that file's error is the one report, so their uses are not unknown.
    pub lost: HashSet<String>,
}

pub(crate) struct FnSig {
    pub item: ItemRef,
    pub name: String,
    pub params: Vec<(String, Ty)>,
    pub ret: Ty,
}

pub(crate) struct SlotSig {
    pub name: String,
    pub ty: Ty,
}

pub(crate) struct ModelSig {
    pub name: String,
    pub inputs: u32,
    pub classes: u32,
    /// The `data` file as written, and where.
    pub data: Option<(String, Span)>,
    /// `centers`, `train`, `validate`, `seed` when given (defaults are applied when training).
    pub centers: Option<u32>,
    pub train: Option<u32>,
    pub validate: Option<u32>,
    pub seed: Option<u64>,
    /// The whole `model` item, where training problems are reported.
    pub span: Span,
    /// Trained by `check_model_data` when the data reads and the sizes fit.
    pub trained: Option<crate::rbf::RbfClassifier>,
    /// A size argument above its bound was reported: the model is not trained.
    pub oversized: bool,
}

pub(crate) struct WorldField {
    pub name: String,
    pub ty: Ty,
    pub offset: u32,
}

pub(crate) struct WorldSig {
    pub name: String,
    pub fields: Vec<WorldField>,
    pub width: u32,
    pub layout: Vec<FieldLayout>,
}

pub(crate) struct ParamSig {
    pub name: String,
    /// `None` when the declaration was invalid (already reported).
    pub kind: Option<ParamKind>,
    pub offset: u32,
    /// The type as written, for the skill table (`real in 0.1..1`).
    pub text: String,
    /// Written `real[N]` (a vector even when N is 1), not `real`.
    pub vector: bool,
    pub span: Span,
}

/// A skill declaration as the checker resolved it (its signature, before
/// lowering); `fsa::SkillSig` is what later phases see of a skill.
pub(crate) struct SkillDecl {
    pub name: String,
    pub params: Vec<ParamSig>,
    pub reads: Vec<SlotId>,
    pub writes: Vec<SlotId>,
    pub wired: Vec<String>,
    pub exits: Vec<String>,
}

impl SkillDecl {
    pub fn has_outcome(&self, name: &str) -> bool {
        self.wired.iter().chain(&self.exits).any(|o| o == name)
    }
}

pub(crate) enum ConstState {
    InProgress,
    Done(Option<(Ty, Vec<f64>)>),
}

/// Everything the checker knows, shared by all passes.
pub(crate) struct Checker<'f> {
    pub files: &'f [LoadedFile],
    pub diags: Vec<Diagnostic>,
    pub scopes: Vec<Scope>,
    pub used_imports: HashSet<(usize, usize)>,
    pub records: Vec<Record>,
    pub record_ids: HashMap<ItemRef, Option<RecordId>>,
    /// Records reported as too wide (E0217): what uses them is skipped.
    pub wide_records: HashSet<ItemRef>,
    pub fn_ids: HashMap<ItemRef, FnId>,
    pub fns: Vec<FnSig>,
    pub slot_ids: HashMap<ItemRef, SlotId>,
    pub slots: Vec<SlotSig>,
    pub model_ids: HashMap<ItemRef, ModelId>,
    pub models: Vec<ModelSig>,
    pub reward_ids: HashMap<ItemRef, usize>,
    pub consts: HashMap<ItemRef, ConstState>,
    pub worlds: HashMap<ItemRef, WorldSig>,
    pub skills: HashMap<ItemRef, SkillDecl>,
    pub outcomes: Vec<String>,
    pub outcome_ids: HashMap<String, OutcomeId>,
    /// The world the program runs on (`None`: no world anywhere).
    pub program_world: Option<ItemRef>,
    /// How many levels of automata each automaton runs below itself (`check_depth`).
    pub fsa_depths: HashMap<ItemRef, u32>,
    /// E0315 found in skill bodies, reported by `check::reuse` with the place of reuse.
    pub world_mismatches: Vec<(ItemRef, Diagnostic)>,
    /// Per file with automata: whether its state values are genes (format 1).
    pub gene_files: HashMap<usize, bool>,
    /// The rewrite of gene-form state values into units (`Checked::upgrade`).
    pub upgrade: Vec<(Span, String)>,
    /// The `world(...)` atoms of properties, lowered once each (by the
    /// atom's span): they join `Program::rewards` after its items, from
    /// index `monitor_base` on (`check/props.rs`).
    /// Each with whether it had errors.
    pub monitor_atoms: Vec<(Span, crate::check::ir::Reward, bool)>,
    pub monitor_base: usize,
}

/// The type of an `enum` item (`Ty::Enum`).
pub(crate) fn enum_ty(e: &ast::EnumItem) -> Ty {
    Ty::Enum(std::sync::Arc::new(super::ty::EnumTy {
        name: e.name.name.clone(),
        variants: e.variants.iter().map(|v| v.name.clone()).collect(),
    }))
}

pub(crate) fn item_name(item: &ast::Item) -> Option<&ast::Ident> {
    Some(match item {
        ast::Item::Project(_) | ast::Item::Use(_) => return None,
        ast::Item::Const(i) => &i.name,
        ast::Item::Type(i) => &i.name,
        ast::Item::Enum(i) => &i.name,
        ast::Item::Fn(i) => &i.name,
        ast::Item::World(i) => &i.name,
        ast::Item::Slot(i) => &i.name,
        ast::Item::Skill(i) => &i.name,
        ast::Item::Model(i) => &i.name,
        ast::Item::Reward(i) => &i.name,
        ast::Item::Evolve(i) => &i.name,
        ast::Item::Fsa(i) => &i.name,
        ast::Item::Property(i) => &i.name,
    })
}

/// How an item kind is called in messages ("`Room` is a world, not a skill").
pub(crate) fn item_kind(item: &ast::Item) -> &'static str {
    match item {
        ast::Item::Project(_) => "project line",
        ast::Item::Use(_) => "import",
        ast::Item::Const(_) => "constant",
        ast::Item::Type(_) => "record type",
        ast::Item::Enum(_) => "enum",
        ast::Item::Fn(_) => "function",
        ast::Item::World(_) => "world",
        ast::Item::Slot(_) => "slot",
        ast::Item::Skill(_) => "skill",
        ast::Item::Model(_) => "model",
        ast::Item::Reward(r) => r.kind.keyword(),
        ast::Item::Evolve(_) => "evolve item",
        ast::Item::Fsa(_) => "automaton",
        ast::Item::Property(_) => "property",
    }
}

pub(crate) fn parse_int(num: &ast::Num) -> Option<i64> {
    num.text.parse::<i64>().ok()
}

pub(crate) fn parse_real(num: &ast::Num) -> Option<f64> {
    num.text.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// True if a number literal is written as an integer (no `.` and no exponent).
pub(crate) fn is_int_literal(num: &ast::Num) -> bool {
    !num.text.contains(['.', 'e', 'E'])
}

impl<'f> Checker<'f> {
    pub fn new(files: &'f [LoadedFile]) -> Checker<'f> {
        Checker {
            files,
            diags: Vec::new(),
            scopes: Vec::new(),
            used_imports: HashSet::new(),
            records: Vec::new(),
            record_ids: HashMap::new(),
            wide_records: HashSet::new(),
            fn_ids: HashMap::new(),
            fns: Vec::new(),
            slot_ids: HashMap::new(),
            slots: Vec::new(),
            model_ids: HashMap::new(),
            models: Vec::new(),
            reward_ids: HashMap::new(),
            consts: HashMap::new(),
            worlds: HashMap::new(),
            skills: HashMap::new(),
            outcomes: Vec::new(),
            outcome_ids: HashMap::new(),
            program_world: None,
            world_mismatches: Vec::new(),
            fsa_depths: HashMap::new(),
            gene_files: HashMap::new(),
            upgrade: Vec::new(),
            monitor_atoms: Vec::new(),
            monitor_base: 0,
        }
    }

    pub fn item(&self, r: ItemRef) -> &'f ast::Item {
        &self.files[r.file].ast.items[r.item]
    }

    pub fn report(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    pub fn intern_outcome(&mut self, name: &str) -> OutcomeId {
        if let Some(id) = self.outcome_ids.get(name) {
            return *id;
        }
        let id = OutcomeId(self.outcomes.len() as u32);
        self.outcomes.push(name.to_string());
        self.outcome_ids.insert(name.to_string(), id);
        id
    }

    /// Every item of a file, with its reference.
    pub fn items_of(&self, file: usize) -> impl Iterator<Item = (ItemRef, &'f ast::Item)> + 'f {
        self.files[file]
            .ast
            .items
            .iter()
            .enumerate()
            .map(move |(item, it)| (ItemRef { file, item }, it))
    }

    /// Every item of every file, in load order.
    pub fn all_items(&self) -> Vec<(ItemRef, &'f ast::Item)> {
        (0..self.files.len())
            .flat_map(|f| self.items_of(f))
            .collect()
    }

    /// What `name` refers to in `file`, marking the import that provides it as used.
    pub fn lookup(&mut self, file: usize, name: &str) -> Option<ItemRef> {
        let (r, import) = *self.scopes[file].names.get(name)?;
        if let Some(i) = import {
            self.used_imports.insert((file, i));
        }
        Some(r)
    }

    /// True if `name` would have come from a broken or unreadable import of `file`.
    pub fn is_lost(&self, file: usize, name: &str) -> bool {
        self.scopes[file].lost.contains(name)
    }

    /// True if a value name of `file` may be unknown only because an import
    /// broke: it may be a lost name or a field of a lost world.
    pub fn may_be_lost(&self, file: usize, name: &str) -> bool {
        self.is_lost(file, name) || !self.scopes[file].lost.is_empty()
    }

    /// Names in scope of `file` whose item satisfies `pred`, for suggestions.
    pub fn scope_names(&self, file: usize, pred: impl Fn(&ast::Item) -> bool) -> Vec<String> {
        let scope = &self.scopes[file];
        scope
            .order
            .iter()
            .filter(|n| {
                scope
                    .names
                    .get(*n)
                    .is_some_and(|(r, _)| pred(self.item(*r)))
            })
            .cloned()
            .collect()
    }

    /// The item a name refers to, which must be of the kind `want` says
    /// (`what` names it in messages); reports unknown names and wrong kinds.
    pub fn expect_item(
        &mut self,
        file: usize,
        ident: &ast::Ident,
        what: &str,
        want: fn(&ast::Item) -> bool,
    ) -> Option<ItemRef> {
        match self.lookup(file, &ident.name) {
            Some(r) if want(self.item(r)) => Some(r),
            Some(r) => {
                let kind = item_kind(self.item(r));
                let d = Diagnostic::new(
                    Code::WrongKindOfItem,
                    format!("`{}` is a {kind}, not a {what}", ident.name),
                )
                .at(ident.span, format!("expected a {what}"));
                self.report(d);
                None
            }
            None => {
                let candidates = self.scope_names(file, want);
                let mut d = Diagnostic::new(
                    Code::UnknownName,
                    format!("unknown {what} `{}`", ident.name),
                )
                .at(ident.span, "not defined or imported here");
                if let Some(help) =
                    suggest::did_you_mean(&ident.name, candidates.iter().map(String::as_str))
                {
                    d = d.with_help(help);
                }
                if !self.is_lost(file, &ident.name) {
                    self.report(d);
                }
                None
            }
        }
    }

    /// Builds every file's scope: own items first (for all files), then imports.
    pub fn build_scopes(&mut self) {
        for file in 0..self.files.len() {
            let mut scope = Scope::default();
            let mut first: HashMap<String, Span> = HashMap::new();
            for (r, item) in self.items_of(file) {
                // Nothing refers to an `evolve` item, so it may share its name
                // with the automaton it searches for.
                let Some(name) = item_name(item).filter(|_| !matches!(item, ast::Item::Evolve(_)))
                else {
                    continue;
                };
                if let Some(prev) = first.get(&name.name) {
                    let d = Diagnostic::new(
                        Code::DuplicateDefinition,
                        format!("`{}` is defined twice", name.name),
                    )
                    .at(name.span, "defined again here")
                    .with_label(*prev, "first defined here")
                    .with_help("rename one of them");
                    self.diags.push(d);
                    continue;
                }
                first.insert(name.name.clone(), name.span);
                scope.names.insert(name.name.clone(), (r, None));
                scope.order.push(name.name.clone());
            }
            self.scopes.push(scope);
        }
        for file in 0..self.files.len() {
            for (r, item) in self.items_of(file) {
                let ast::Item::Use(u) = item else { continue };
                let Some(&target) = self.files[file].use_targets.get(&r.item) else {
                    // The file could not be read (reported); its names are lost.
                    let names = u.names.iter().map(|n| n.name.clone());
                    self.scopes[file].lost.extend(names);
                    continue;
                };
                for name in &u.names {
                    self.import(file, target, name);
                }
            }
        }
    }

    fn import(&mut self, file: usize, target: usize, name: &ast::Ident) {
        if self.files[target].broken && !self.scopes[target].names.contains_key(&name.name) {
            // The item may be in the part the parser could not read; its error says enough.
            self.scopes[file].lost.insert(name.name.clone());
            return;
        }
        let found = self.scopes[target]
            .names
            .get(&name.name)
            .filter(|(_, import)| import.is_none())
            .map(|(r, _)| *r);
        let Some(r) = found else {
            let own: Vec<String> = self.scopes[target]
                .order
                .iter()
                .filter(|n| self.scopes[target].names[*n].1.is_none())
                .cloned()
                .collect();
            let mut d = Diagnostic::new(
                Code::UnknownImport,
                format!(
                    "`{}` is not defined in `{}`",
                    name.name, self.files[target].name
                ),
            )
            .at(name.span, "not found in that module");
            if let Some(help) = suggest::did_you_mean(&name.name, own.iter().map(String::as_str)) {
                d = d.with_help(help);
            }
            self.diags.push(d);
            return;
        };
        if let Some((prev, _)) = self.scopes[file].names.get(&name.name) {
            let prev_span = item_name(self.item(*prev)).map_or(name.span, |i| i.span);
            let same = *prev == r;
            let msg = if same {
                format!("`{}` is imported twice", name.name)
            } else {
                format!("`{}` is defined twice", name.name)
            };
            let mut d =
                Diagnostic::new(Code::DuplicateDefinition, msg).at(name.span, "imported here");
            if prev.file == file {
                d = d
                    .with_label(prev_span, "also defined here")
                    .with_help("rename the item or drop the import");
            } else {
                d = d.with_help("drop one of the imports");
            }
            self.diags.push(d);
            return;
        }
        let scope = &mut self.scopes[file];
        let index = scope.imports.len();
        scope.imports.push(Import {
            name: name.name.clone(),
            span: name.span,
        });
        scope.names.insert(name.name.clone(), (r, Some(index)));
        scope.order.push(name.name.clone());
    }

    pub(super) fn warn_unused_imports(&mut self) {
        let mut out = Vec::new();
        for (file, scope) in self.scopes.iter().enumerate() {
            for (i, imp) in scope.imports.iter().enumerate() {
                if !self.used_imports.contains(&(file, i)) {
                    out.push(
                        Diagnostic::new(
                            Code::UnusedImport,
                            format!("unused import `{}`", imp.name),
                        )
                        .at(imp.span, "never used in this file")
                        .with_help("remove it from the `use`"),
                    );
                }
            }
        }
        self.diags.extend(out);
    }

    /// Resolves a written type in `file`.
    pub fn resolve_type(&mut self, file: usize, t: &ast::TypeExpr) -> Ty {
        match t {
            ast::TypeExpr::Real(_) => Ty::Real,
            ast::TypeExpr::Int(_) => Ty::Int,
            ast::TypeExpr::Bool(_) => Ty::Bool,
            ast::TypeExpr::Vector { len, span } => match self.vector_len(len, *span) {
                Some(n) => Ty::Vector(n),
                None => Ty::Error,
            },
            ast::TypeExpr::Named(ident) => {
                let is_type = |i: &ast::Item| matches!(i, ast::Item::Type(_) | ast::Item::Enum(_));
                match self.expect_item(file, ident, "type", is_type) {
                    Some(r) => match self.item(r) {
                        ast::Item::Enum(e) => enum_ty(e),
                        _ => self.record_of(r, ident.span).map_or(Ty::Error, Ty::Record),
                    },
                    None => Ty::Error,
                }
            }
            ast::TypeExpr::Array { elem, dims, span } => {
                let mut ty = self.resolve_type(file, elem);
                let lens: Vec<Option<u32>> = dims.iter().map(|d| self.array_len(file, d)).collect();
                // Innermost first: `int[3][2]` is 3 arrays of `int[2]`.
                for n in lens.into_iter().rev() {
                    ty = match (ty, n) {
                        (Ty::Error, _) | (_, None) => Ty::Error,
                        (t, Some(n)) => {
                            let size = u64::from(t.size(&self.records).max(1)) * u64::from(n);
                            if size > u64::from(MAX_VALUE_WIDTH) {
                                let d = Diagnostic::new(
                                    Code::ValueTooWide,
                                    format!("this array is wider than {MAX_VALUE_WIDTH} numbers"),
                                )
                                .at(*span, format!("its elements take {size} numbers"))
                                .with_help(
                                    "a value is copied whole at every step; use a shorter array",
                                );
                                self.report(d);
                                Ty::Error
                            } else {
                                Ty::array(t, n)
                            }
                        }
                    };
                }
                ty
            }
        }
    }

    /// Whether a world declared in `file` has a field called `name` (read
    /// from the syntax: array lengths are resolved before worlds are).
    fn is_world_field_name(&self, file: usize, name: &str) -> bool {
        self.items_of(file).any(|(_, item)| match item {
            ast::Item::World(w) => w
                .members
                .iter()
                .any(|m| matches!(m, ast::WorldMember::Field { name: n, .. } if n.name == name)),
            _ => false,
        })
    }

    /// The length of an array type: a whole number or an `int` constant, from 1 to
    /// `MAX_VECTOR_LEN`.
    fn array_len(&mut self, file: usize, len: &ast::ArrayLen) -> Option<u32> {
        let (value, span, text) = match len {
            ast::ArrayLen::Num(n) => return self.vector_len(n, n.span),
            ast::ArrayLen::Const(id) => {
                let not_constant = |what: String, label: &str| {
                    Diagnostic::new(
                        Code::ArrayLenNotConstant,
                        format!(
                            "an array length must be a constant, but `{}` is {what}",
                            id.name
                        ),
                    )
                    .at(id.span, label)
                    .with_help("write a number, or the name of an `int` constant (`const N = 3`)")
                };
                let found = match self.lookup(file, &id.name) {
                    Some(r) if !matches!(self.item(r), ast::Item::Const(_)) => {
                        let kind = item_kind(self.item(r));
                        self.report(not_constant(
                            format!("a {kind}"),
                            "not known before the run",
                        ));
                        return None;
                    }
                    None if self.is_world_field_name(file, &id.name) => {
                        self.report(not_constant("a world field".into(), "drawn at run time"));
                        return None;
                    }
                    _ => self
                        .expect_item(file, id, "constant", |i| matches!(i, ast::Item::Const(_)))?,
                };
                match self.const_value(found) {
                    Some((Ty::Int, v)) if v.len() == 1 => (v[0], id.span, id.name.clone()),
                    Some((t, _)) => {
                        let d = Diagnostic::new(
                            Code::ArrayLenNotConstant,
                            format!(
                                "an array length must be an `int`, but `{}` is a `{}`",
                                id.name,
                                t.name(&self.records)
                            ),
                        )
                        .at(id.span, "not a whole number")
                        .with_help("declare the constant as a whole number, as in `const N = 3`");
                        self.report(d);
                        return None;
                    }
                    None => return None,
                }
            }
        };
        if value >= 1.0 && value <= f64::from(MAX_VECTOR_LEN) {
            return Some(value as u32);
        }
        let d = Diagnostic::new(
            Code::ArrayLenNotConstant,
            format!("an array length must be from 1 to {MAX_VECTOR_LEN}, but `{text}` is {value}"),
        )
        .at(span, "not a valid length")
        .with_help("give the array at least one element");
        self.report(d);
        None
    }

    /// The length of `real[N]`, a whole number from 1 to `MAX_VECTOR_LEN`.
    pub fn vector_len(&mut self, len: &ast::Num, span: Span) -> Option<u32> {
        match parse_int(len) {
            Some(0) => {
                let d = Diagnostic::new(Code::EmptyVector, "a vector type of length zero")
                    .at(span, "`real[0]` holds nothing")
                    .with_help("give the vector at least one element");
                self.report(d);
                None
            }
            Some(n) if (1..=MAX_VECTOR_LEN as i64).contains(&n) => Some(n as u32),
            _ => {
                let d = Diagnostic::new(
                    Code::TypeMismatch,
                    format!(
                        "expected a whole number of elements from 1 to {MAX_VECTOR_LEN}, found `{}`",
                        len.text
                    ),
                )
                .at(len.span, "not a vector length");
                self.report(d);
                None
            }
        }
    }

    /// The record type an item declares, resolved on first use.
    pub fn record_of(&mut self, r: ItemRef, used_at: Span) -> Option<RecordId> {
        if self.wide_records.contains(&r) {
            return None;
        }
        match self.record_ids.get(&r) {
            Some(Some(id)) => return Some(*id),
            Some(None) => {
                let ast::Item::Type(t) = self.item(r) else {
                    return None;
                };
                let d = Diagnostic::new(
                    Code::RecursiveType,
                    format!("record `{}` contains itself", t.name.name),
                )
                .at(used_at, "used inside its own definition")
                .with_label(t.name.span, "record defined here")
                .with_help("records are flat values; remove the field that refers back");
                self.report(d);
                return None;
            }
            None => {}
        }
        let ast::Item::Type(t) = self.item(r) else {
            return None;
        };
        self.record_ids.insert(r, None);
        let mut fields: Vec<(String, Ty)> = Vec::new();
        let mut spans: HashMap<&str, Span> = HashMap::new();
        let mut ok = true;
        for f in &t.fields {
            if let Some(prev) = spans.get(f.name.name.as_str()) {
                let d = Diagnostic::new(
                    Code::DuplicateDefinition,
                    format!("field `{}` is declared twice", f.name.name),
                )
                .at(f.name.span, "declared again here")
                .with_label(*prev, "first declared here");
                self.report(d);
                continue;
            }
            spans.insert(&f.name.name, f.name.span);
            let ty = self.resolve_type(r.file, &f.ty);
            ok &= ty != Ty::Error;
            fields.push((f.name.name.clone(), ty));
        }
        // A record holding one too wide is too wide itself; it was reported once.
        let holds_wide = t.fields.iter().any(|f| match &f.ty {
            ast::TypeExpr::Named(n) => self.scopes[r.file]
                .names
                .get(&n.name)
                .is_some_and(|(inner, _)| self.wide_records.contains(inner)),
            _ => false,
        });
        if holds_wide {
            self.wide_records.insert(r);
            return None;
        }
        if !ok {
            // Keep the record usable with its good fields; errors were reported.
            fields.retain(|(_, t)| *t != Ty::Error);
        }
        // Sizes from the fields' own (each already bounded), in u64: nothing
        // is laid out, so 30 records doubling each other cost 30 additions.
        let mut size = 0u64;
        let mut width = 0u64;
        for (i, (_, fty)) in fields.iter().enumerate() {
            size += u64::from(fty.size(&self.records).max(1));
            width += u64::from(fty.width(&self.records));
            if size > u64::from(MAX_VALUE_WIDTH) {
                let field = t.fields.iter().find(|f| f.name.name == fields[i].0);
                let mut d = Diagnostic::new(
                    Code::ValueTooWide,
                    format!(
                        "record `{}` is wider than {MAX_VALUE_WIDTH} numbers",
                        t.name.name
                    ),
                )
                .at(t.name.span, "this record");
                if let Some(f) = field {
                    d = d.with_label(f.span, format!("its fields reach {size} numbers here"));
                }
                d = d.with_help(
                    "a value is copied whole at every step; use fewer or smaller fields",
                );
                self.report(d);
                // Types using it are not reported again (`record_of` returns `None`).
                self.wide_records.insert(r);
                return None;
            }
        }
        let id = RecordId(self.records.len() as u32);
        self.records.push(Record {
            name: t.name.name.clone(),
            fields,
            width: width as u32,
            size: size as u32,
        });
        self.record_ids.insert(r, Some(id));
        Some(id)
    }

    /// Flat layout of a value of type `ty` named `name` at `offset`, leaves only.
    pub fn layout(&self, name: &str, ty: &Ty, offset: u32, out: &mut Vec<FieldLayout>) {
        match ty {
            Ty::Record(id) => {
                let mut off = offset;
                for (fname, fty) in &self.records[id.0 as usize].fields {
                    self.layout(&format!("{name}.{fname}"), fty, off, out);
                    off += fty.width(&self.records);
                }
            }
            // An array of records: each element's leaves (`toys[0].x`).
            Ty::Array(elem, n)
                if matches!(**elem, Ty::Record(_) | Ty::Array(..) | Ty::Vector(_)) =>
            {
                let w = elem.width(&self.records);
                for i in 0..*n {
                    self.layout(&format!("{name}[{i}]"), elem, offset + i * w, out);
                }
            }
            _ => out.push(FieldLayout {
                name: name.to_string(),
                ty: ty.name(&self.records),
                offset,
                width: ty.width(&self.records),
                shape: ty.shape(&self.records),
            }),
        }
    }

    /// Assigns ids and resolves the signatures of every item of every file.
    pub fn collect_signatures(&mut self) {
        let all = self.all_items();
        // Ids first, so that signatures and bodies may refer to items declared later.
        for (r, item) in &all {
            match item {
                ast::Item::Fn(_) => {
                    self.fn_ids.insert(*r, FnId(self.fn_ids.len() as u32));
                }
                ast::Item::Slot(_) => {
                    self.slot_ids.insert(*r, SlotId(self.slot_ids.len() as u32));
                }
                ast::Item::Model(_) => {
                    self.model_ids
                        .insert(*r, ModelId(self.model_ids.len() as u32));
                }
                ast::Item::Reward(_) => {
                    self.reward_ids.insert(*r, self.reward_ids.len());
                }
                _ => {}
            }
        }
        for (r, item) in all {
            match item {
                ast::Item::Type(t) => {
                    self.record_of(r, t.name.span);
                }
                ast::Item::Enum(e) => self.enum_decl(e),
                ast::Item::Fn(f) => {
                    let mut params: Vec<(String, Ty)> = Vec::new();
                    for p in &f.params {
                        if params.iter().any(|(n, _)| *n == p.name.name) {
                            let d = Diagnostic::new(
                                Code::DuplicateDefinition,
                                format!("parameter `{}` is declared twice", p.name.name),
                            )
                            .at(p.name.span, "declared again here");
                            self.report(d);
                        }
                        let ty = self.resolve_type(r.file, &p.ty);
                        params.push((p.name.name.clone(), ty));
                    }
                    let ret = self.resolve_type(r.file, &f.ret);
                    self.fns.push(FnSig {
                        item: r,
                        name: f.name.name.clone(),
                        params,
                        ret,
                    });
                }
                ast::Item::Slot(s) => {
                    let ty = self.resolve_type(r.file, &s.ty);
                    self.slots.push(SlotSig {
                        name: s.name.name.clone(),
                        ty,
                    });
                }
                ast::Item::World(w) => {
                    let sig = self.world_sig(r.file, w);
                    self.worlds.insert(r, sig);
                }
                ast::Item::Skill(s) => {
                    let sig = self.skill_decl(r.file, s);
                    self.skills.insert(r, sig);
                }
                ast::Item::Model(m) => {
                    let sig = self.model_sig(m);
                    self.models.push(sig);
                }
                _ => {}
            }
        }
    }

    fn world_sig(&mut self, file: usize, w: &ast::WorldItem) -> WorldSig {
        let mut fields: Vec<WorldField> = Vec::new();
        let mut spans: HashMap<&str, Span> = HashMap::new();
        let mut layout = Vec::new();
        let mut offset = 0u32;
        let mut too_wide = false;
        for m in &w.members {
            let ast::WorldMember::Field { name, ty, .. } = m else {
                continue;
            };
            if let Some(prev) = spans.get(name.name.as_str()) {
                let d = Diagnostic::new(
                    Code::DuplicateDefinition,
                    format!("world field `{}` is declared twice", name.name),
                )
                .at(name.span, "declared again here")
                .with_label(*prev, "first declared here");
                self.report(d);
                continue;
            }
            spans.insert(&name.name, name.span);
            let ty = self.resolve_type(file, ty);
            let width = ty.width(&self.records);
            let end = u64::from(offset) + u64::from(ty.size(&self.records));
            if !too_wide && end > u64::from(MAX_FRAME_WIDTH) {
                // Checked before laying out: the layout has one entry per number.
                too_wide = true;
                let d = Diagnostic::new(
                    Code::FrameTooWide,
                    format!(
                        "world `{}` is wider than {MAX_FRAME_WIDTH} numbers",
                        w.name.name
                    ),
                )
                .at(name.span, format!("its fields reach {end} numbers here"))
                .with_label(w.name.span, "this world")
                .with_help(
                    "every trial draws and holds the whole world; use fewer or smaller fields",
                );
                self.report(d);
            }
            if !too_wide {
                self.layout(&name.name, &ty, offset, &mut layout);
            }
            fields.push(WorldField {
                name: name.name.clone(),
                ty,
                offset,
            });
            offset = offset.saturating_add(width);
        }
        WorldSig {
            name: w.name.name.clone(),
            fields,
            width: offset,
            layout,
        }
    }

    fn range(&mut self, range: &ast::RangeLit) -> Option<(f64, f64)> {
        let (lo, hi) = (parse_real(&range.lo)?, parse_real(&range.hi)?);
        if lo >= hi {
            let d = Diagnostic::new(
                Code::BadRange,
                format!("the range `{}..{}` is empty", range.lo.text, range.hi.text),
            )
            .at(range.span, "the low end is not below the high end")
            .with_help(format!(
                "write the smaller number first, as in `{}..{}`",
                range.hi.text, range.lo.text
            ));
            self.report(d);
            return None;
        }
        Some((lo, hi))
    }

    /// `int in a..b`: whole-number bounds within ±2^53 (exact as reals), `a <= b`.
    fn int_range(&mut self, range: &ast::RangeLit) -> Option<(i64, i64)> {
        const EXACT: i64 = 1 << 53;
        let bound = |n: &ast::Num| {
            parse_int(n).filter(|v| is_int_literal(n) && (-EXACT..=EXACT).contains(v))
        };
        let (lo, hi) = match (bound(&range.lo), bound(&range.hi)) {
            (Some(lo), Some(hi)) => (lo, hi),
            _ => {
                let d = Diagnostic::new(
                    Code::BadIntParam,
                    format!(
                        "the bounds of `int in {}..{}` must be whole numbers",
                        range.lo.text, range.hi.text
                    ),
                )
                .at(range.span, "not whole numbers (within ±2^53)")
                .with_help("write integers, as in `int in 1..4`; for a real, use `real in lo..hi`");
                self.report(d);
                return None;
            }
        };
        if lo > hi {
            let d = Diagnostic::new(
                Code::BadIntParam,
                format!(
                    "the range `int in {}..{}` is empty",
                    range.lo.text, range.hi.text
                ),
            )
            .at(range.span, "the low end is above the high end")
            .with_help(format!(
                "both ends are included: write `int in {}..{}`",
                range.hi.text, range.lo.text
            ));
            self.report(d);
            return None;
        }
        Some((lo, hi))
    }

    fn skill_decl(&mut self, file: usize, s: &ast::SkillItem) -> SkillDecl {
        let mut params: Vec<ParamSig> = Vec::new();
        let mut offset = 0u32;
        let mut genes = 0u64;
        let mut reported_genes = false;
        for p in &s.params {
            if params.iter().any(|q| q.name == p.name.name) {
                let d = Diagnostic::new(
                    Code::DuplicateDefinition,
                    format!("parameter `{}` is declared twice", p.name.name),
                )
                .at(p.name.span, "declared again here");
                self.report(d);
            }
            let (kind, text) = self.param_kind(file, &p.ty);
            let this_offset = offset;
            if let Some(k) = kind
                .as_ref()
                .filter(|k| !matches!(k, ParamKind::Ctrnn { .. }))
            {
                // Saturating: too many genes is reported just below.
                offset = offset.saturating_add(k.n_genes() as u32);
            }
            // Each kind is bounded, so a sum in u64 cannot overflow.
            genes += kind.as_ref().map_or(0, |k| k.n_genes() as u64);
            if genes > u64::from(MAX_SKILL_GENES) && !reported_genes {
                reported_genes = true;
                let d = Diagnostic::new(
                    Code::TooManyGenes,
                    format!(
                        "skill `{}` takes more than {MAX_SKILL_GENES} genes",
                        s.name.name
                    ),
                )
                .at(p.span, format!("its parameters reach {genes} genes here"))
                .with_help(
                    "every state of every automaton holds them; use fewer or smaller parameters",
                );
                self.report(d);
            }
            let vector = matches!(p.ty, ast::ParamTy::Vector { .. });
            params.push(ParamSig {
                name: p.name.name.clone(),
                kind,
                offset: this_offset,
                text,
                vector,
                span: p.span,
            });
        }
        let reads = self.slot_list(file, &s.reads, "reads");
        let writes = self.slot_list(file, &s.writes, "writes");
        let mut wired = Vec::new();
        let mut exits = Vec::new();
        let mut seen: HashMap<&str, Span> = HashMap::new();
        for o in &s.outcomes {
            if let Some(prev) = seen.get(o.name.name.as_str()) {
                let d = Diagnostic::new(
                    Code::DuplicateOutcome,
                    format!("outcome `{}` is declared twice", o.name.name),
                )
                .at(o.name.span, "declared again here")
                .with_label(*prev, "first declared here")
                .with_help("each outcome is listed once, either wired or `exit`");
                self.report(d);
                continue;
            }
            seen.insert(&o.name.name, o.name.span);
            let what = if o.exit { "exit" } else { "outcome" };
            if let Some(d) = reserved_outcome(&o.name.name, o.name.span, what) {
                self.report(d);
            }
            if o.exit { &mut exits } else { &mut wired }.push(o.name.name.clone());
        }
        SkillDecl {
            name: s.name.name.clone(),
            params,
            reads,
            writes,
            wired,
            exits,
        }
    }

    fn slot_list(&mut self, file: usize, names: &[ast::Ident], clause: &str) -> Vec<SlotId> {
        let mut out: Vec<SlotId> = Vec::new();
        for n in names {
            let r = match self.lookup(file, &n.name) {
                Some(r) if matches!(self.item(r), ast::Item::Slot(_)) => r,
                Some(r) => {
                    let kind = item_kind(self.item(r));
                    let d = Diagnostic::new(
                        Code::NotASlot,
                        format!("`{}` is a {kind}, not a slot", n.name),
                    )
                    .at(n.span, format!("`{clause}` lists slots only"));
                    self.report(d);
                    continue;
                }
                None => {
                    let candidates = self.scope_names(file, |i| matches!(i, ast::Item::Slot(_)));
                    let mut d =
                        Diagnostic::new(Code::UnknownName, format!("unknown slot `{}`", n.name))
                            .at(n.span, "not defined or imported here");
                    d = match suggest::did_you_mean(&n.name, candidates.iter().map(String::as_str))
                    {
                        Some(help) => d.with_help(help),
                        None => d.with_help(format!(
                            "declare it with `slot {}: real[3]` (or its type)",
                            n.name
                        )),
                    };
                    if !self.is_lost(file, &n.name) {
                        self.report(d);
                    }
                    continue;
                }
            };
            let id = self.slot_ids[&r];
            if out.contains(&id) {
                let d = Diagnostic::new(
                    Code::DuplicateDefinition,
                    format!("slot `{}` is listed twice", n.name),
                )
                .at(n.span, format!("already in `{clause}`"));
                self.report(d);
                continue;
            }
            out.push(id);
        }
        out
    }

    /// The gene mapping a parameter type declares, and its text for the table.
    /// An enum needs at least one variant, each named once (a choice
    /// parameter is stored as the variant's index).
    fn enum_decl(&mut self, e: &ast::EnumItem) {
        if e.variants.is_empty() {
            let d = Diagnostic::new(
                Code::EmptyEnum,
                format!("enum `{}` has no variants", e.name.name),
            )
            .at(e.name.span, "declared without variants")
            .with_help("name its variants: `enum Side { left, right }`");
            self.report(d);
        }
        for (k, v) in e.variants.iter().enumerate() {
            if let Some(first) = e.variants[..k].iter().find(|w| w.name == v.name) {
                let d = Diagnostic::new(
                    Code::DuplicateVariant,
                    format!("enum `{}` names `{}` twice", e.name.name, v.name),
                )
                .at(v.span, "named again here")
                .at(first.span, "first named here")
                .with_help("remove one of them, or rename it");
                self.report(d);
            }
        }
    }

    fn param_kind(&mut self, file: usize, ty: &ast::ParamTy) -> (Option<ParamKind>, String) {
        match ty {
            ast::ParamTy::Int { range, .. } => {
                let text = format!("int in {}..{}", range.lo.text, range.hi.text);
                (
                    self.int_range(range)
                        .map(|(lo, hi)| ParamKind::Int { lo, hi }),
                    text,
                )
            }
            ast::ParamTy::Bool { .. } => (Some(ParamKind::Bool), "bool".into()),
            ast::ParamTy::Named { name, .. } => {
                let found = self.lookup(file, &name.name);
                if let Some(ast::Item::Enum(e)) = found.map(|r| self.item(r)) {
                    // Variants named twice are reported by `enum_decl`; the
                    // first of each name is the one a state's value picks.
                    let variants: Vec<String> = e.variants.iter().map(|v| v.name.clone()).collect();
                    let text = format!("one of {} {{{}}}", e.name.name, variants.join(", "));
                    if variants.is_empty() {
                        return (None, text);
                    }
                    let kind = ParamKind::Choice {
                        name: e.name.name.clone(),
                        variants,
                    };
                    return (Some(kind), text);
                }
                let what = match found {
                    Some(r) => format!("`{}` is a {}", name.name, item_kind(self.item(r))),
                    None => match name.name.as_str() {
                        "real" => "`real` needs its range".to_string(),
                        "int" => "`int` needs its range".to_string(),
                        _ => format!("`{}` is not a parameter kind", name.name),
                    },
                };
                let d = Diagnostic::new(
                    Code::NotAParamKind,
                    format!("evolution cannot set a parameter of type `{}`", name.name),
                )
                .at(name.span, what)
                .with_help(
                    "parameters are `real in lo..hi`, `real[N] in lo..hi`, `int in a..b`, `bool`, \
                     an enum's name or `ctrnn(...)`",
                );
                self.report(d);
                (None, name.name.clone())
            }
            ast::ParamTy::Real { range, .. } => {
                let text = format!("real in {}..{}", range.lo.text, range.hi.text);
                (
                    self.range(range)
                        .map(|(lo, hi)| ParamKind::Real { len: 1, lo, hi }),
                    text,
                )
            }
            ast::ParamTy::Vector { len, range, span } => {
                let text = format!("real[{}] in {}..{}", len.text, range.lo.text, range.hi.text);
                let n = self.vector_len(len, *span);
                let r = self.range(range);
                match (n, r) {
                    (Some(len), Some((lo, hi))) => (Some(ParamKind::Real { len, lo, hi }), text),
                    _ => (None, text),
                }
            }
            ast::ParamTy::Kind { kind, args, span } => {
                let text = format!(
                    "{}({})",
                    kind.name,
                    args.iter()
                        .map(|a| match &a.value {
                            ast::KindValue::Num(n) => format!("{}: {}", a.name.name, n.text),
                            ast::KindValue::Range(r) =>
                                format!("{}: {}..{}", a.name.name, r.lo.text, r.hi.text),
                        })
                        .collect::<Vec<_>>()
                        .join(", ")
                );
                if kind.name != "ctrnn" {
                    let mut d = Diagnostic::new(
                        Code::UnknownParamKind,
                        format!("unknown parameter kind `{}`", kind.name),
                    )
                    .at(kind.span, "not a parameter kind");
                    d = match suggest::did_you_mean(&kind.name, ["ctrnn"]) {
                        Some(help) => d.with_help(help),
                        None => d.with_help(
                            "parameters are `real in lo..hi`, `real[N] in lo..hi`, `int in a..b`, `bool` or `ctrnn(...)`",
                        ),
                    };
                    self.report(d);
                    return (None, text);
                }
                (self.ctrnn(args, *span), text)
            }
        }
    }

    fn ctrnn(&mut self, args: &[ast::KindArg], span: Span) -> Option<ParamKind> {
        const KEYS: [&str; 4] = ["inputs", "outputs", "hidden", "weights"];
        let mut counts: [Option<u32>; 3] = [None; 3];
        let mut weights: Option<(f64, f64)> = None;
        let mut seen: Vec<&str> = Vec::new();
        let mut ok = true;
        for a in args {
            let key = a.name.name.as_str();
            let Some(pos) = KEYS.iter().position(|k| *k == key) else {
                let mut d =
                    Diagnostic::new(Code::BadCtrnn, format!("`ctrnn` has no argument `{key}`"))
                        .at(a.name.span, "unknown argument");
                d = match suggest::did_you_mean(key, KEYS) {
                    Some(help) => d.with_help(help),
                    None => {
                        d.with_help("the arguments are `inputs`, `outputs`, `hidden` and `weights`")
                    }
                };
                self.report(d);
                ok = false;
                continue;
            };
            if seen.contains(&key) {
                let d = Diagnostic::new(Code::BadCtrnn, format!("`{key}` is given twice"))
                    .at(a.name.span, "given again here");
                self.report(d);
                ok = false;
                continue;
            }
            seen.push(key);
            match (&a.value, pos) {
                (ast::KindValue::Num(n), 0..=2) => match parse_int(n) {
                    Some(v)
                        if (if pos == 2 { 0 } else { 1 }..=i64::from(MAX_NEURONS)).contains(&v) =>
                    {
                        counts[pos] = Some(v as u32)
                    }
                    _ => {
                        let least = if pos == 2 { "0" } else { "1" };
                        let d = Diagnostic::new(
                            Code::BadCtrnn,
                            format!("`{key}` must be a whole number from {least} to {MAX_NEURONS}, found `{}`", n.text),
                        )
                        .at(n.span, "not a neuron count");
                        self.report(d);
                        ok = false;
                    }
                },
                (ast::KindValue::Range(r), 3) => match self.range(r) {
                    Some(w) => weights = Some(w),
                    None => ok = false,
                },
                (v, _) => {
                    let (found, want) = match v {
                        ast::KindValue::Num(_) => ("a number", "a range such as `-4..4`"),
                        ast::KindValue::Range(_) => ("a range", "a whole number"),
                    };
                    let d = Diagnostic::new(
                        Code::BadCtrnn,
                        format!("`{key}` takes {want}, found {found}"),
                    )
                    .at(a.span, format!("expected {want}"));
                    self.report(d);
                    ok = false;
                }
            }
        }
        let missing: Vec<&str> = KEYS.iter().copied().filter(|k| !seen.contains(k)).collect();
        if !missing.is_empty() {
            let list = missing
                .iter()
                .map(|m| format!("`{m}`"))
                .collect::<Vec<_>>()
                .join(", ");
            let d = Diagnostic::new(Code::BadCtrnn, format!("`ctrnn` is missing {list}"))
                .at(span, "incomplete network")
                .with_help("write all four, as in `ctrnn(inputs: 3, outputs: 3, hidden: 0, weights: -4..4)`");
            self.report(d);
            return None;
        }
        let (Some(inputs), Some(outputs), Some(hidden), Some((lo, hi)), true) =
            (counts[0], counts[1], counts[2], weights, ok)
        else {
            return None;
        };
        // Genes grow with the square of the neurons: bound them together.
        let neurons = inputs + outputs + hidden;
        if neurons > MAX_NEURONS {
            let d = Diagnostic::new(
                Code::BadCtrnn,
                format!("the network has {neurons} neurons, more than {MAX_NEURONS}"),
            )
            .at(span, format!("{inputs} + {outputs} + {hidden} neurons"))
            .with_help(format!(
                "`inputs`, `outputs` and `hidden` together may be at most {MAX_NEURONS}"
            ));
            self.report(d);
            return None;
        }
        Some(ParamKind::Ctrnn {
            inputs,
            outputs,
            hidden,
            lo,
            hi,
        })
    }

    fn model_sig(&mut self, m: &ast::ModelItem) -> ModelSig {
        let mut sig = ModelSig {
            name: m.name.name.clone(),
            inputs: 0,
            classes: 0,
            data: None,
            centers: None,
            train: None,
            validate: None,
            seed: None,
            span: m.span,
            trained: None,
            oversized: false,
        };
        let ast::ExprKind::Call { callee, args } = &m.value.kind else {
            let d = Diagnostic::new(Code::BadModel, "a model is made by a model kind")
                .at(m.value.span, "not a model kind")
                .with_help(
                    "write `rbf_classifier(data: \"file.csv\", inputs: N, classes: N, ...)`",
                );
            self.report(d);
            return sig;
        };
        if callee.name != "rbf_classifier" {
            let mut d = Diagnostic::new(
                Code::BadModel,
                format!("unknown model kind `{}`", callee.name),
            )
            .at(callee.span, "not a model kind");
            d = match suggest::did_you_mean(&callee.name, ["rbf_classifier"]) {
                Some(help) => d.with_help(help),
                None => d.with_help("the only model kind is `rbf_classifier`"),
            };
            self.report(d);
            return sig;
        }
        const KEYS: [&str; 7] = [
            "data", "inputs", "classes", "centers", "train", "validate", "seed",
        ];
        let mut seen: Vec<&str> = Vec::new();
        for a in args {
            let Some(name) = &a.name else {
                let d = Diagnostic::new(Code::BadModel, "model arguments are named")
                    .at(a.span, "unnamed argument")
                    .with_help("write `name: value`, as in `inputs: 5`");
                self.report(d);
                continue;
            };
            let key = name.name.as_str();
            if !KEYS.contains(&key) {
                let mut d = Diagnostic::new(
                    Code::BadModel,
                    format!("`rbf_classifier` has no argument `{key}`"),
                )
                .at(name.span, "unknown argument");
                if let Some(help) = suggest::did_you_mean(key, KEYS) {
                    d = d.with_help(help);
                }
                self.report(d);
                continue;
            }
            if seen.contains(&key) {
                let d = Diagnostic::new(Code::BadModel, format!("`{key}` is given twice"))
                    .at(name.span, "given again here");
                self.report(d);
                continue;
            }
            seen.push(key);
            match (&a.value.kind, key) {
                (ast::ExprKind::Str(path), "data") => sig.data = Some((path.clone(), a.value.span)),
                // A seed may be 0; every other number counts something.
                (ast::ExprKind::Num(n), "seed") if parse_int(n).is_some_and(|v| v >= 0) => {
                    sig.seed = parse_int(n).map(|v| v as u64);
                }
                (ast::ExprKind::Num(n), k)
                    if k != "data" && parse_int(n).is_some_and(|v| v >= 1) =>
                {
                    let v = parse_int(n).unwrap_or(0).min(u32::MAX as i64) as u32;
                    // Training runs on every check: its sizes are bounded (`limits`).
                    let most = match k {
                        "inputs" => Some((MAX_VALUE_WIDTH, "a model input is one vector")),
                        "centers" => Some((MAX_CENTERS, "training costs rows × centres²")),
                        "train" => Some((MAX_TRAIN_ROWS, "training runs on every check")),
                        _ => None,
                    };
                    if let Some((most, why)) = most.filter(|(most, _)| v > *most) {
                        let d = Diagnostic::new(
                            Code::BadModel,
                            format!("`{k}` may be at most {most}, found `{}`", n.text),
                        )
                        .at(a.value.span, "too large")
                        .with_note(why.to_string());
                        self.report(d);
                        sig.oversized = true;
                        continue;
                    }
                    match k {
                        "inputs" => sig.inputs = v,
                        "classes" => sig.classes = v,
                        "centers" => sig.centers = Some(v),
                        "train" => sig.train = Some(v),
                        "validate" => sig.validate = Some(v),
                        _ => {}
                    }
                }
                _ => {
                    let want = if key == "data" {
                        "a file name in quotes"
                    } else if key == "seed" {
                        "a whole number of at least 0"
                    } else {
                        "a whole number of at least 1"
                    };
                    let d = Diagnostic::new(Code::BadModel, format!("`{key}` takes {want}"))
                        .at(a.value.span, format!("expected {want}"));
                    self.report(d);
                }
            }
        }
        let missing: Vec<String> = ["data", "inputs", "classes"]
            .iter()
            .filter(|k| !seen.contains(*k))
            .map(|k| format!("`{k}`"))
            .collect();
        if !missing.is_empty() {
            let d = Diagnostic::new(
                Code::BadModel,
                format!("`rbf_classifier` is missing {}", missing.join(", ")),
            )
            .at(callee.span, "incomplete model");
            self.report(d);
        }
        sig
    }
}

/// The longest vector a type may declare. Every value is a run of `f64`s
/// copied by the interpreter, so a typo such as `real[3000000000]` must be a
/// diagnostic rather than gigabytes allocated per trial.
pub const MAX_VECTOR_LEN: u32 = MAX_VALUE_WIDTH;

/// E0450: `timeout` and `fault` are how fsac ends a run (the limit, a
/// run-time fault); an outcome or exit of that name could not be told apart
/// from them, and every export gives both endings their own states.
pub(crate) fn reserved_outcome(name: &str, span: Span, what: &str) -> Option<Diagnostic> {
    matches!(name, "timeout" | "fault").then(|| {
        Diagnostic::new(
            Code::ReservedOutcome,
            format!("`{name}` is reserved: fsac ends a run with `{name}` itself"),
        )
        .at(span, format!("this {what}"))
        .with_help(format!(
            "choose another name (`{name}` is the ending fsac gives a run {})",
            if name == "timeout" {
                "that reaches its transition limit"
            } else {
                "that faults"
            }
        ))
    })
}

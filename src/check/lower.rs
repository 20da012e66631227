//! Bodies: type checking and lowering to IR in one walk.
//!
//! Every expression is checked and lowered at once, returning its type and
//! its IR. A mistake is reported where it is found and yields `Ty::Error`,
//! which fits everywhere, so one mistake gives one diagnostic and the walk
//! goes on to find the others. Constant subexpressions are folded as the IR
//! is built.

use super::resolve::{item_kind, Checker, ItemRef};
use super::suggest;
use super::ty::Ty;
use crate::check::ir::{self, Base, BinOp, Builtin, FnId, ParamKind, SlotId, UnOp};
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast::{self, BinaryOp, ExprKind, UnaryOp};

/// What kind of body is being lowered; it decides which names exist.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Mode {
    Skill(ItemRef),
    Fn(FnId),
    /// A world initialiser; `drawn` fields are available (the earlier ones).
    World {
        world: ItemRef,
        drawn: usize,
    },
    Reward,
    Const,
}

struct Local {
    name: String,
    offset: u32,
    ty: Ty,
}

pub(crate) struct Body {
    pub file: usize,
    pub mode: Mode,
    locals: Vec<Local>,
    pub n_locals: u32,
    /// Functions called, for the recursion check.
    pub calls: Vec<(FnId, Span)>,
    world_checked: bool,
}

impl Body {
    pub fn new(file: usize, mode: Mode) -> Body {
        Body {
            file,
            mode,
            locals: Vec::new(),
            n_locals: 0,
            calls: Vec::new(),
            world_checked: false,
        }
    }

    fn alloc(&mut self, width: u32) -> u32 {
        let offset = self.n_locals;
        self.n_locals += width;
        offset
    }

    fn local(&self, name: &str) -> Option<&Local> {
        self.locals.iter().rev().find(|l| l.name == name)
    }
}

/// A `ctrnn` parameter as `settle` sees it.
struct Network<'a> {
    name: &'a str,
    /// Its index in the skill's parameters.
    index: u32,
    inputs: u32,
    outputs: u32,
    /// Its declaration.
    span: Span,
}

/// Where an assignment stores.
struct Place {
    root: Root,
    offset: u32,
    ty: Ty,
    index: Option<(ir::Expr, u32)>,
}

#[derive(Clone, Copy)]
enum Root {
    Local,
    World,
    Slot(SlotId),
}

/// A world field as seen from a body.
enum FieldLookup {
    Found {
        offset: u32,
        ty: Ty,
    },
    /// Drawn after the initialiser being lowered (`index` is the field's position).
    Later {
        index: usize,
    },
    Ambiguous(Vec<String>),
    None,
}

fn mk(kind: ir::ExprKind, width: u32, span: Span) -> ir::Expr {
    ir::Expr { kind, width, span }
}

pub(crate) fn konst(values: Vec<f64>, span: Span) -> ir::Expr {
    let width = values.len() as u32;
    mk(ir::ExprKind::Const(values), width, span)
}

fn error(span: Span) -> (Ty, ir::Expr) {
    (Ty::Error, konst(Vec::new(), span))
}

fn unparen(e: &ast::Expr) -> &ast::Expr {
    match &e.kind {
        ExprKind::Paren(inner) => unparen(inner),
        _ => e,
    }
}

fn as_const(e: &ir::Expr) -> Option<&[f64]> {
    match &e.kind {
        ir::ExprKind::Const(v) => Some(v),
        _ => None,
    }
}

fn scalar(e: &ir::Expr) -> Option<f64> {
    as_const(e).filter(|v| v.len() == 1).map(|v| v[0])
}

fn b2f(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// Folds the top node of `e` if its operands are constants.
fn fold(e: ir::Expr) -> ir::Expr {
    use ir::ExprKind as K;
    let span = e.span;
    let value: Option<Vec<f64>> = match &e.kind {
        K::Unary { op, expr } => scalar(expr).map(|v| {
            vec![match op {
                UnOp::Neg => -v,
                UnOp::Not => b2f(v == 0.0),
            }]
        }),
        K::Binary { op, lhs, rhs } => match (as_const(lhs), as_const(rhs)) {
            (Some(l), Some(r)) => match op {
                BinOp::Eq => Some(vec![b2f(l == r)]),
                BinOp::Ne => Some(vec![b2f(l != r)]),
                _ if l.len() == 1 && r.len() == 1 => {
                    let (a, b) = (l[0], r[0]);
                    match op {
                        BinOp::Add => Some(a + b),
                        BinOp::Sub => Some(a - b),
                        BinOp::Mul => Some(a * b),
                        BinOp::Div => Some(a / b),
                        // Division by zero is a run-time fault; leave it to the interpreter.
                        BinOp::IntDiv if b != 0.0 => Some((a / b).trunc()),
                        BinOp::Rem if b != 0.0 => Some(a % b),
                        BinOp::Lt => Some(b2f(a < b)),
                        BinOp::Le => Some(b2f(a <= b)),
                        BinOp::Gt => Some(b2f(a > b)),
                        BinOp::Ge => Some(b2f(a >= b)),
                        BinOp::And => Some(b2f(a != 0.0 && b != 0.0)),
                        BinOp::Or => Some(b2f(a != 0.0 || b != 0.0)),
                        _ => None,
                    }
                    .map(|v| vec![v])
                }
                _ => None,
            },
            _ => None,
        },
        K::Pack(parts) => {
            let mut out = Vec::new();
            let mut all = true;
            for p in parts {
                match as_const(p) {
                    Some(v) => out.extend_from_slice(v),
                    None => all = false,
                }
            }
            all.then_some(out)
        }
        K::Extract { expr, offset } => as_const(expr).and_then(|v| {
            let start = *offset as usize;
            v.get(start..start + e.width as usize).map(<[f64]>::to_vec)
        }),
        K::Builtin { func, args } => {
            let vals: Option<Vec<f64>> = args.iter().map(scalar).collect();
            vals.and_then(|v| pure_builtin(*func, &v)).map(|x| vec![x])
        }
        _ => None,
    };
    match value {
        Some(v) if v.len() as u32 == e.width => konst(v, span),
        _ => e,
    }
}

/// The value of a deterministic builtin on constants (random ones are not folded).
fn pure_builtin(func: Builtin, a: &[f64]) -> Option<f64> {
    use Builtin as B;
    Some(match (func, a) {
        (B::Sqrt, [x]) => x.sqrt(),
        (B::Abs, [x]) => x.abs(),
        (B::Sin, [x]) => x.sin(),
        (B::Cos, [x]) => x.cos(),
        (B::Tan, [x]) => x.tan(),
        (B::Exp, [x]) => x.exp(),
        (B::Ln, [x]) => x.ln(),
        (B::Floor, [x]) => x.floor(),
        (B::Ceil, [x]) => x.ceil(),
        (B::Atan2, [y, x]) => y.atan2(*x),
        (B::Pow, [x, y]) => x.powf(*y),
        (B::Hypot, [x, y]) => x.hypot(*y),
        (B::Min, [x, y]) => x.min(*y),
        (B::Max, [x, y]) => x.max(*y),
        (B::Clamp, [x, lo, hi]) => x.max(*lo).min(*hi),
        _ => return None,
    })
}

/// The builtin functions: name, IR builtin and parameter names (results are typed in `call`).
const BUILTINS: &[(&str, Builtin, &[&str])] = &[
    ("sqrt", Builtin::Sqrt, &["x"]),
    ("abs", Builtin::Abs, &["x"]),
    ("sin", Builtin::Sin, &["x"]),
    ("cos", Builtin::Cos, &["x"]),
    ("tan", Builtin::Tan, &["x"]),
    ("exp", Builtin::Exp, &["x"]),
    ("ln", Builtin::Ln, &["x"]),
    ("floor", Builtin::Floor, &["x"]),
    ("ceil", Builtin::Ceil, &["x"]),
    ("atan2", Builtin::Atan2, &["y", "x"]),
    ("pow", Builtin::Pow, &["a", "b"]),
    ("hypot", Builtin::Hypot, &["x", "y"]),
    ("min", Builtin::Min, &["a", "b"]),
    ("max", Builtin::Max, &["a", "b"]),
    ("clamp", Builtin::Clamp, &["x", "lo", "hi"]),
    ("uniform", Builtin::Uniform, &["lo", "hi"]),
    ("normal", Builtin::Normal, &["mean", "sd"]),
    ("random_unit", Builtin::RandomUnit, &["n"]),
    ("chance", Builtin::Chance, &["p"]),
];

fn bin_op(op: BinaryOp) -> BinOp {
    match op {
        BinaryOp::Or => BinOp::Or,
        BinaryOp::And => BinOp::And,
        BinaryOp::Eq => BinOp::Eq,
        BinaryOp::Ne => BinOp::Ne,
        BinaryOp::Lt => BinOp::Lt,
        BinaryOp::Le => BinOp::Le,
        BinaryOp::Gt => BinOp::Gt,
        BinaryOp::Ge => BinOp::Ge,
        BinaryOp::Add | BinaryOp::Coalesce => BinOp::Add,
        BinaryOp::Sub => BinOp::Sub,
        BinaryOp::Mul => BinOp::Mul,
        BinaryOp::Div => BinOp::Div,
        BinaryOp::Rem => BinOp::Rem,
    }
}

fn end_span(span: Span) -> Span {
    Span {
        source: span.source,
        start: span.end.saturating_sub(1).max(span.start),
        end: span.end,
    }
}

impl<'f> Checker<'f> {
    fn ty_name(&self, t: &Ty) -> String {
        t.name(&self.records)
    }

    fn width(&self, t: &Ty) -> u32 {
        t.width(&self.records)
    }

    /// Reports "expected X, found Y" unless `found` fits `want`.
    pub(crate) fn expect(&mut self, want: &Ty, found: &Ty, span: Span, label: &str) -> bool {
        if want.accepts(found) {
            return true;
        }
        let d = Diagnostic::new(
            Code::TypeMismatch,
            format!(
                "expected `{}`, found `{}`",
                self.ty_name(want),
                self.ty_name(found)
            ),
        )
        .at(span, label);
        self.report(d);
        false
    }

    pub(crate) fn expr(&mut self, b: &mut Body, e: &'f ast::Expr) -> (Ty, ir::Expr) {
        let span = e.span;
        match &e.kind {
            ExprKind::Num(n) => {
                let v = n.text.parse::<f64>().unwrap_or(f64::NAN);
                let ty = if super::resolve::is_int_literal(n) {
                    Ty::Int
                } else {
                    Ty::Real
                };
                (ty, konst(vec![v], span))
            }
            ExprKind::Bool(v) => (Ty::Bool, konst(vec![b2f(*v)], span)),
            ExprKind::Str(_) => (Ty::Str, konst(Vec::new(), span)),
            ExprKind::Name(id) => self.name(b, id),
            ExprKind::Paren(inner) => self.expr(b, inner),
            ExprKind::Vector(elems) => {
                if elems.is_empty() {
                    let d = Diagnostic::new(Code::EmptyVector, "an empty vector")
                        .at(span, "a vector needs at least one element");
                    self.report(d);
                    return error(span);
                }
                let mut parts = Vec::new();
                let mut ok = true;
                for el in elems {
                    let (t, x) = self.expr(b, el);
                    ok &= self.expect(&Ty::Real, &t, el.span, "vector elements are numbers")
                        && t != Ty::Error;
                    parts.push(x);
                }
                if !ok {
                    // One wrong element is one mistake; the vector itself is not reported again.
                    return error(span);
                }
                let n = parts.len() as u32;
                (Ty::Vector(n), fold(mk(ir::ExprKind::Pack(parts), n, span)))
            }
            ExprKind::Unary { op, expr } => {
                let (t, x) = self.expr(b, expr);
                let (ty, op) = match op {
                    UnaryOp::Neg => {
                        if !t.is_numeric() && !t.is_quiet() {
                            self.expect(&Ty::Real, &t, expr.span, "`-` needs a number");
                            return error(span);
                        }
                        (t, UnOp::Neg)
                    }
                    UnaryOp::Not => {
                        if !self.expect(&Ty::Bool, &t, expr.span, "`!` needs a `bool`") {
                            return error(span);
                        }
                        (Ty::Bool, UnOp::Not)
                    }
                };
                (
                    ty,
                    fold(mk(
                        ir::ExprKind::Unary {
                            op,
                            expr: Box::new(x),
                        },
                        1,
                        span,
                    )),
                )
            }
            ExprKind::Binary {
                op: BinaryOp::Coalesce,
                lhs,
                rhs,
            } => self.coalesce(b, lhs, rhs, span),
            ExprKind::Binary { op, lhs, rhs } => self.binary(b, *op, lhs, rhs, span),
            ExprKind::Call { callee, args } => self.call(b, callee, args, span),
            ExprKind::Method {
                receiver,
                name,
                args,
            } => self.method(b, receiver, name, args, span),
            ExprKind::Field { expr, name } => {
                let (t, x) = self.expr(b, expr);
                match self.field_of(&t, name) {
                    Some((offset, fty)) => {
                        let w = self.width(&fty);
                        (
                            fty,
                            fold(mk(
                                ir::ExprKind::Extract {
                                    expr: Box::new(x),
                                    offset,
                                },
                                w,
                                span,
                            )),
                        )
                    }
                    None => error(span),
                }
            }
            ExprKind::Index { expr, index } => {
                let (t, x) = self.expr(b, expr);
                let (it, ix) = self.expr(b, index);
                let Some(len) = self.vector_of(&t, expr.span) else {
                    return error(span);
                };
                self.expect(&Ty::Int, &it, index.span, "an index is an `int`");
                match self.const_index(&ix, len, index.span) {
                    Some(Some(i)) => (
                        Ty::Real,
                        fold(mk(
                            ir::ExprKind::Extract {
                                expr: Box::new(x),
                                offset: i,
                            },
                            1,
                            span,
                        )),
                    ),
                    Some(None) => error(span),
                    None => (
                        Ty::Real,
                        mk(
                            ir::ExprKind::Index {
                                expr: Box::new(x),
                                index: Box::new(ix),
                            },
                            1,
                            span,
                        ),
                    ),
                }
            }
            ExprKind::If {
                cond,
                then_block,
                else_branch,
            } => self.if_expr(b, cond, then_block, else_branch, span),
        }
    }

    /// The length of a vector type; reports indexing anything else.
    fn vector_of(&mut self, t: &Ty, span: Span) -> Option<u32> {
        match t {
            Ty::Vector(n) => Some(*n),
            t if t.is_quiet() => None,
            t => {
                let d = Diagnostic::new(
                    Code::NotIndexable,
                    format!("`{}` cannot be indexed", self.ty_name(t)),
                )
                .at(span, "not a vector")
                .with_help("only `real[N]` values have elements");
                self.report(d);
                None
            }
        }
    }

    /// `Some(Some(i))` for a valid constant index, `Some(None)` for a reported
    /// out-of-bounds one, `None` when the index is computed at run time.
    fn const_index(&mut self, ix: &ir::Expr, len: u32, span: Span) -> Option<Option<u32>> {
        let v = scalar(ix)?;
        if v >= 0.0 && v < len as f64 && v.fract() == 0.0 {
            return Some(Some(v as u32));
        }
        let d = Diagnostic::new(
            Code::IndexOutOfBounds,
            format!("index {v} is out of bounds for `real[{len}]`"),
        )
        .at(span, "no such element")
        .with_help(format!("indices run from 0 to {}", len.saturating_sub(1)));
        self.report(d);
        Some(None)
    }

    /// Offset and type of a record field; reports non-records and unknown fields.
    fn field_of(&mut self, t: &Ty, name: &ast::Ident) -> Option<(u32, Ty)> {
        let id = match t {
            Ty::Record(id) => *id,
            t if t.is_quiet() => return None,
            t => {
                let d = Diagnostic::new(
                    Code::NotARecord,
                    format!("`{}` has no fields", self.ty_name(t)),
                )
                .at(name.span, format!("no field `{}`", name.name))
                .with_help("only record values have fields");
                self.report(d);
                return None;
            }
        };
        let rec = &self.records[id.0 as usize];
        let mut offset = 0;
        for (fname, fty) in &rec.fields {
            if *fname == name.name {
                return Some((offset, fty.clone()));
            }
            offset += fty.width(&self.records);
        }
        let rec_name = rec.name.clone();
        let help = suggest::did_you_mean(&name.name, rec.fields.iter().map(|(n, _)| n.as_str()));
        let fields = rec
            .fields
            .iter()
            .map(|(n, _)| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", ");
        let mut d = Diagnostic::new(
            Code::UnknownField,
            format!("record `{rec_name}` has no field `{}`", name.name),
        )
        .at(name.span, "unknown field");
        d = match help {
            Some(h) => d.with_help(h),
            None => d.with_note(format!("its fields are {fields}")),
        };
        self.report(d);
        None
    }

    fn binary(
        &mut self,
        b: &mut Body,
        op: BinaryOp,
        lhs: &'f ast::Expr,
        rhs: &'f ast::Expr,
        span: Span,
    ) -> (Ty, ir::Expr) {
        let (lt, l) = self.expr(b, lhs);
        let (rt, r) = self.expr(b, rhs);
        let sym = op.as_str();
        let mut bop = bin_op(op);
        let ty = match op {
            BinaryOp::And | BinaryOp::Or => {
                let a = self.expect(&Ty::Bool, &lt, lhs.span, &format!("`{sym}` needs a `bool`"));
                let c = self.expect(&Ty::Bool, &rt, rhs.span, &format!("`{sym}` needs a `bool`"));
                if !(a && c) {
                    return error(span);
                }
                Ty::Bool
            }
            BinaryOp::Eq | BinaryOp::Ne => {
                let comparable =
                    matches!(lt.join(&rt), Some(t) if !matches!(t, Ty::Unit | Ty::Str));
                if !comparable {
                    let d = Diagnostic::new(
                        Code::TypeMismatch,
                        format!(
                            "cannot compare `{}` with `{}`",
                            self.ty_name(&lt),
                            self.ty_name(&rt)
                        ),
                    )
                    .at(span, format!("`{sym}` needs two values of the same type"));
                    self.report(d);
                    return error(span);
                }
                Ty::Bool
            }
            _ => {
                let mut ok = true;
                for (t, s) in [(&lt, lhs.span), (&rt, rhs.span)] {
                    if !t.is_numeric() && !t.is_quiet() {
                        let d = Diagnostic::new(
                            Code::TypeMismatch,
                            format!("expected a number, found `{}`", self.ty_name(t)),
                        )
                        .at(s, format!("`{sym}` needs numbers"));
                        self.report(d);
                        ok = false;
                    }
                }
                if !ok {
                    return error(span);
                }
                let both_int = lt == Ty::Int && rt == Ty::Int;
                match op {
                    BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge => Ty::Bool,
                    _ if lt.is_quiet() || rt.is_quiet() => Ty::Error,
                    BinaryOp::Div if both_int => {
                        bop = BinOp::IntDiv;
                        Ty::Int
                    }
                    _ if both_int => Ty::Int,
                    _ => Ty::Real,
                }
            }
        };
        (
            ty,
            fold(mk(
                ir::ExprKind::Binary {
                    op: bop,
                    lhs: Box::new(l),
                    rhs: Box::new(r),
                },
                1,
                span,
            )),
        )
    }

    /// `slot ?? default`.
    fn coalesce(
        &mut self,
        b: &mut Body,
        lhs: &'f ast::Expr,
        rhs: &'f ast::Expr,
        span: Span,
    ) -> (Ty, ir::Expr) {
        if let ExprKind::Name(id) = &unparen(lhs).kind {
            if let Some(r) = self.slot_ref(b, &id.name) {
                let read = self.read_slot(b, id, r);
                let (dt, d) = self.expr(b, rhs);
                let Some((slot, ty)) = read else {
                    return error(span);
                };
                self.expect(&ty, &dt, rhs.span, "the default must have the slot's type");
                let w = self.width(&ty);
                return (
                    ty,
                    mk(
                        ir::ExprKind::Coalesce {
                            slot,
                            default: Box::new(d),
                        },
                        w,
                        span,
                    ),
                );
            }
        }
        let (t, _) = self.expr(b, lhs);
        self.expr(b, rhs);
        if !t.is_quiet() {
            let d = Diagnostic::new(
                Code::TypeMismatch,
                format!("expected a slot before `??`, found `{}`", self.ty_name(&t)),
            )
            .at(lhs.span, "this value is never empty")
            .with_help("`??` gives a default for a slot that may be empty; drop it here");
            self.report(d);
        }
        error(span)
    }

    /// Whether `name` in this body is a slot (and not shadowed by anything nearer).
    fn slot_ref(&mut self, b: &Body, name: &str) -> Option<ItemRef> {
        if b.local(name).is_some() {
            return None;
        }
        if let Mode::Skill(r) = b.mode {
            let sig = &self.skills[&r];
            if sig.params.iter().any(|p| p.name == name) || sig.has_outcome(name) {
                return None;
            }
        }
        if self.names_world_field(b, name) {
            return None;
        }
        let r = *self.scopes[b.file].names.get(name).map(|(r, _)| r)?;
        if !matches!(self.item(r), ast::Item::Slot(_)) {
            return None;
        }
        self.lookup(b.file, name)
    }

    /// Whether `name` is a field of a world this body sees (which shadows items), without
    /// reporting or marking anything.
    fn names_world_field(&self, b: &Body, name: &str) -> bool {
        let has = |w: &ItemRef| {
            self.worlds
                .get(w)
                .is_some_and(|s| s.fields.iter().any(|f| f.name == name))
        };
        match b.mode {
            Mode::World { world, .. } => has(&world),
            // TODO(layers): HashMap::values (order-free: any); use a BTreeMap or say why here.
            #[allow(clippy::disallowed_methods)]
            Mode::Skill(_) | Mode::Reward => self.scopes[b.file]
                .names
                .values()
                .any(|(r, _)| matches!(self.item(*r), ast::Item::World(_)) && has(r)),
            Mode::Fn(_) | Mode::Const => false,
        }
    }

    /// Checks that this body may read the slot; returns its id and type.
    fn read_slot(&mut self, b: &Body, id: &ast::Ident, r: ItemRef) -> Option<(SlotId, Ty)> {
        let slot = self.slot_ids[&r];
        let ty = self.slots[slot.0 as usize].ty.clone();
        match b.mode {
            Mode::Skill(s) if self.skills[&s].reads.contains(&slot) => Some((slot, ty)),
            Mode::Skill(s) => {
                let skill = self.skills[&s].name.clone();
                let d = Diagnostic::new(
                    Code::SlotNotRead,
                    format!(
                        "skill `{skill}` reads slot `{}` without declaring it",
                        id.name
                    ),
                )
                .at(id.span, "read here")
                .with_help(format!(
                    "add `reads {}` to the signature of `{skill}`",
                    id.name
                ));
                self.report(d);
                None
            }
            _ => {
                let d = Diagnostic::new(
                    Code::SlotNotRead,
                    format!("slot `{}` is read outside a skill body", id.name),
                )
                .at(id.span, "read here")
                .with_help("slots exist while an automaton runs; only skill bodies can read them");
                self.report(d);
                None
            }
        }
    }

    /// A world field of the world this body acts on.
    fn world_field(&mut self, b: &mut Body, name: &str, span: Span) -> FieldLookup {
        let world = match b.mode {
            Mode::World { world, drawn } => {
                let sig = &self.worlds[&world];
                return match sig.fields.iter().position(|f| f.name == name) {
                    Some(i) if i < drawn => FieldLookup::Found {
                        offset: sig.fields[i].offset,
                        ty: sig.fields[i].ty.clone(),
                    },
                    Some(index) => FieldLookup::Later { index },
                    None => FieldLookup::None,
                };
            }
            Mode::Skill(_) | Mode::Reward => {
                let worlds = self.scope_names(b.file, |i| matches!(i, ast::Item::World(_)));
                match worlds.len() {
                    0 => return FieldLookup::None,
                    1 => {
                        let Some(w) = self.lookup(b.file, &worlds[0]) else {
                            return FieldLookup::None;
                        };
                        w
                    }
                    _ => {
                        let has = worlds.iter().any(|w| {
                            let r = self.scopes[b.file].names[w].0;
                            self.worlds
                                .get(&r)
                                .is_some_and(|s| s.fields.iter().any(|f| f.name == name))
                        });
                        return if has {
                            FieldLookup::Ambiguous(worlds)
                        } else {
                            FieldLookup::None
                        };
                    }
                }
            }
            Mode::Fn(_) | Mode::Const => return FieldLookup::None,
        };
        let Some(sig) = self.worlds.get(&world) else {
            return FieldLookup::None;
        };
        let Some(f) = sig.fields.iter().find(|f| f.name == name) else {
            return FieldLookup::None;
        };
        let found = FieldLookup::Found {
            offset: f.offset,
            ty: f.ty.clone(),
        };
        if self.program_world.is_some_and(|p| p != world) && !b.world_checked {
            b.world_checked = true;
            let (this, program) = (
                sig.name.clone(),
                self.worlds[&self.program_world.unwrap_or(world)]
                    .name
                    .clone(),
            );
            let d = Diagnostic::new(
                Code::WorldMismatch,
                format!("this acts on world `{this}`, but the program runs on `{program}`"),
            )
            .at(span, format!("`{name}` is a field of `{this}`"))
            .with_help("use one world for every skill and reward of a program");
            // A skill's mismatch gets a label where it is reused (`check::reuse`).
            match b.mode {
                Mode::Skill(r) => self.world_mismatches.push((r, d)),
                _ => self.report(d),
            }
        }
        found
    }

    fn name(&mut self, b: &mut Body, id: &'f ast::Ident) -> (Ty, ir::Expr) {
        let span = id.span;
        let n = id.name.as_str();
        if n == "exit" {
            if matches!(b.mode, Mode::Reward) {
                return (Ty::Outcome, mk(ir::ExprKind::Ending, 1, span));
            }
            let d = Diagnostic::new(Code::ExitOutsideReward, "`exit` is a value only in rewards")
                .at(span, "not in a reward")
                .with_help("`exit` is the outcome a trial ended with; compare it in a `reward`");
            self.report(d);
            return error(span);
        }
        if let Some(l) = b.local(n) {
            let w = self.width(&l.ty);
            return (
                l.ty.clone(),
                mk(
                    ir::ExprKind::Load {
                        base: Base::Local,
                        offset: l.offset,
                    },
                    w,
                    span,
                ),
            );
        }
        if let Mode::Skill(r) = b.mode {
            let sig = &self.skills[&r];
            if let Some(p) = sig.params.iter().find(|p| p.name == n) {
                return match &p.kind {
                    Some(ParamKind::Real { len, .. }) => {
                        let ty = if p.vector { Ty::Vector(*len) } else { Ty::Real };
                        (
                            ty,
                            mk(
                                ir::ExprKind::Load {
                                    base: Base::Param,
                                    offset: p.offset,
                                },
                                *len,
                                span,
                            ),
                        )
                    }
                    Some(ParamKind::Ctrnn { .. }) => {
                        let d = Diagnostic::new(
                            Code::WrongKindOfItem,
                            format!("`{n}` is a network, not a value"),
                        )
                        .at(span, "a `ctrnn` parameter")
                        .with_help(format!("run it with `{n}.settle(input, steps: 30)`"));
                        self.report(d);
                        error(span)
                    }
                    None => error(span),
                };
            }
            if sig.has_outcome(n) {
                let o = self.intern_outcome(n);
                return (Ty::Outcome, mk(ir::ExprKind::Outcome(o), 1, span));
            }
        }
        if matches!(b.mode, Mode::Reward) {
            if n == "transitions" {
                return (Ty::Int, mk(ir::ExprKind::Transitions, 1, span));
            }
            if let Some(o) = self.outcome_ids.get(n) {
                return (Ty::Outcome, mk(ir::ExprKind::Outcome(*o), 1, span));
            }
        }
        match self.world_field(b, n, span) {
            FieldLookup::Found { offset, ty } => {
                let w = self.width(&ty);
                return (
                    ty,
                    mk(
                        ir::ExprKind::Load {
                            base: Base::World,
                            offset,
                        },
                        w,
                        span,
                    ),
                );
            }
            FieldLookup::Later { index } => {
                let drawn = match b.mode {
                    Mode::World { drawn, .. } => drawn,
                    _ => 0,
                };
                let msg = if index == drawn {
                    format!("world field `{n}` is used in its own initialiser")
                } else {
                    format!("world field `{n}` is used before it is drawn")
                };
                let d = Diagnostic::new(Code::FieldNotYetDrawn, msg)
                    .at(span, "not drawn yet")
                    .with_help("fields are drawn in order; move this field below the ones it uses");
                self.report(d);
                return error(span);
            }
            FieldLookup::Ambiguous(worlds) => {
                let list = worlds
                    .iter()
                    .map(|w| format!("`{w}`"))
                    .collect::<Vec<_>>()
                    .join(", ");
                let d = Diagnostic::new(
                    Code::SeveralWorlds,
                    format!("`{n}` is a world field, but several worlds are in scope: {list}"),
                )
                .at(span, "which world?")
                .with_help(
                    "keep one world per file: drop the other imports or move the skills apart",
                );
                self.report(d);
                return error(span);
            }
            FieldLookup::None => {}
        }
        if let Some(r) = self.lookup(b.file, n) {
            return match self.item(r) {
                ast::Item::Const(_) => match self.const_value(r) {
                    Some((ty, v)) => (ty, konst(v, span)),
                    None => error(span),
                },
                ast::Item::Slot(_) => {
                    if self.read_slot(b, id, r).is_some() {
                        // `read_slot` succeeds only in skill bodies; suggest one of the skill's outcomes.
                        let outcome = match b.mode {
                            Mode::Skill(s) => {
                                let sig = &self.skills[&s];
                                sig.wired
                                    .iter()
                                    .chain(&sig.exits)
                                    .next()
                                    .cloned()
                                    .unwrap_or_default()
                            }
                            _ => String::new(),
                        };
                        let d = Diagnostic::new(
                            Code::UncheckedSlotRead,
                            format!("slot `{n}` may be empty"),
                        )
                        .at(span, "read without a default")
                        .with_help(format!(
                            "write `{n} ?? default` or `let x = {n} else {{ return {outcome} }}`"
                        ));
                        self.report(d);
                    }
                    error(span)
                }
                item => {
                    let kind = item_kind(item);
                    let d = Diagnostic::new(
                        Code::WrongKindOfItem,
                        format!("`{n}` is a {kind}, not a value"),
                    )
                    .at(span, "expected a value");
                    self.report(d);
                    error(span)
                }
            };
        }
        if let Mode::Skill(r) = b.mode {
            if self.outcome_ids.contains_key(n) {
                let skill = self.skills[&r].name.clone();
                let d = Diagnostic::new(
                    Code::ForeignOutcome,
                    format!("`{n}` is not an outcome of skill `{skill}`"),
                )
                .at(span, "not declared by this skill")
                .with_help(format!(
                    "add it to the outcomes of `{skill}`, as in `-> ... | {n}`"
                ));
                self.report(d);
                return error(span);
            }
        }
        // TODO(layers): HashMap::iter (order-free: min); use a BTreeMap or say why here.
        #[allow(clippy::disallowed_methods)]
        let owner = self
            .worlds
            .iter()
            .filter(|(_, w)| w.fields.iter().any(|f| f.name == n))
            .map(|(r, w)| (*r, w.name.clone()))
            .min();
        if let Some((_, world)) = owner {
            let d = match b.mode {
                Mode::Fn(_) | Mode::Const => Diagnostic::new(
                    Code::NoWorld,
                    format!("world field `{n}` cannot be used here"),
                )
                .at(span, "functions and constants do not see the world")
                .with_help(format!("pass `{n}` as an argument")),
                _ => Diagnostic::new(
                    Code::NoWorld,
                    format!("`{n}` is a field of world `{world}`, which is not in scope"),
                )
                .at(span, "no world in scope of this file")
                .with_help(format!("import the world, as in `use module.{world}`")),
            };
            self.report(d);
            return error(span);
        }
        let mut candidates: Vec<String> = b.locals.iter().map(|l| l.name.clone()).collect();
        if let Mode::Skill(r) = b.mode {
            let sig = &self.skills[&r];
            candidates.extend(sig.params.iter().map(|p| p.name.clone()));
            candidates.extend(sig.wired.iter().chain(&sig.exits).cloned());
        }
        if let Mode::World { world, drawn } = b.mode {
            candidates.extend(
                self.worlds[&world]
                    .fields
                    .iter()
                    .take(drawn)
                    .map(|f| f.name.clone()),
            );
        } else if matches!(b.mode, Mode::Skill(_) | Mode::Reward) {
            for w in self.scope_names(b.file, |i| matches!(i, ast::Item::World(_))) {
                let r = self.scopes[b.file].names[&w].0;
                candidates.extend(self.worlds[&r].fields.iter().map(|f| f.name.clone()));
            }
        }
        candidates.extend(self.scope_names(b.file, |i| {
            matches!(i, ast::Item::Const(_) | ast::Item::Slot(_))
        }));
        let mut d = Diagnostic::new(Code::UnknownName, format!("unknown name `{n}`"))
            .at(span, "not defined here");
        if let Some(help) = suggest::did_you_mean(n, candidates.iter().map(String::as_str)) {
            d = d.with_help(help);
        }
        self.report(d);
        error(span)
    }

    /// Matches call arguments to parameter names: one expression (or none) per parameter.
    fn match_args(
        &mut self,
        callee: &str,
        params: &[&str],
        args: &'f [ast::Arg],
        span: Span,
    ) -> (Vec<Option<&'f ast::Expr>>, bool) {
        let mut slots: Vec<Option<&'f ast::Expr>> = vec![None; params.len()];
        let mut ok = true;
        let mut named = false;
        let mut positional = 0;
        let total_positional = args.iter().filter(|a| a.name.is_none()).count();
        for a in args {
            match &a.name {
                None if named => {
                    let d = Diagnostic::new(
                        Code::PositionalAfterNamed,
                        "a positional argument after a named one",
                    )
                    .at(a.span, "positional argument")
                    .with_help("put positional arguments first, or name this one too");
                    self.report(d);
                    ok = false;
                }
                None => {
                    if positional == params.len() {
                        let d = Diagnostic::new(
                            Code::WrongArgCount,
                            format!(
                                "`{callee}` takes {} argument{}, found {total_positional}",
                                params.len(),
                                if params.len() == 1 { "" } else { "s" }
                            ),
                        )
                        .at(a.span, "one too many");
                        self.report(d);
                        ok = false;
                    } else if positional < params.len() {
                        slots[positional] = Some(&a.value);
                    }
                    positional += 1;
                }
                Some(n) => {
                    named = true;
                    match params.iter().position(|p| *p == n.name) {
                        None => {
                            let mut d = Diagnostic::new(
                                Code::UnknownArgName,
                                format!("`{callee}` has no parameter `{}`", n.name),
                            )
                            .at(n.span, "unknown parameter");
                            d = match suggest::did_you_mean(&n.name, params.iter().copied()) {
                                Some(h) => d.with_help(h),
                                None => d.with_note(format!(
                                    "its parameters are {}",
                                    params
                                        .iter()
                                        .map(|p| format!("`{p}`"))
                                        .collect::<Vec<_>>()
                                        .join(", ")
                                )),
                            };
                            self.report(d);
                            ok = false;
                        }
                        Some(i) if slots[i].is_some() => {
                            let d = Diagnostic::new(
                                Code::DuplicateArg,
                                format!("parameter `{}` is given twice", n.name),
                            )
                            .at(n.span, "given again here");
                            self.report(d);
                            ok = false;
                        }
                        Some(i) => slots[i] = Some(&a.value),
                    }
                }
            }
        }
        let missing: Vec<String> = params
            .iter()
            .zip(&slots)
            .filter(|(_, s)| s.is_none())
            .map(|(p, _)| format!("`{p}`"))
            .collect();
        if !missing.is_empty() && positional <= params.len() {
            let d = Diagnostic::new(
                Code::MissingArg,
                format!(
                    "missing argument{} {} for `{callee}`",
                    if missing.len() == 1 { "" } else { "s" },
                    missing.join(", ")
                ),
            )
            .at(span, "in this call");
            self.report(d);
            ok = false;
        }
        (slots, ok)
    }

    /// Lowers matched arguments against parameter types.
    fn lower_args(
        &mut self,
        b: &mut Body,
        slots: &[Option<&'f ast::Expr>],
        types: &[Ty],
    ) -> Vec<ir::Expr> {
        let mut out = Vec::new();
        for (s, want) in slots.iter().zip(types) {
            if let Some(e) = s {
                let (t, x) = self.expr(b, e);
                let label = format!("expected `{}`", self.ty_name(want));
                self.expect(want, &t, e.span, &label);
                out.push(x);
            }
        }
        out
    }

    fn call(
        &mut self,
        b: &mut Body,
        callee: &'f ast::Ident,
        args: &'f [ast::Arg],
        span: Span,
    ) -> (Ty, ir::Expr) {
        let name = callee.name.as_str();
        if let Some(r) = self.lookup(b.file, name) {
            match self.item(r) {
                ast::Item::Fn(_) => {
                    let id = self.fn_ids[&r];
                    let sig = &self.fns[id.0 as usize];
                    let names: Vec<String> = sig.params.iter().map(|(n, _)| n.clone()).collect();
                    let types: Vec<Ty> = sig.params.iter().map(|(_, t)| t.clone()).collect();
                    let ret = sig.ret.clone();
                    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
                    let (slots, ok) = self.match_args(name, &refs, args, span);
                    let xs = self.lower_args(b, &slots, &types);
                    b.calls.push((id, callee.span));
                    if !ok {
                        return (ret, konst(Vec::new(), span));
                    }
                    let w = self.width(&ret);
                    return (ret, mk(ir::ExprKind::Call { func: id, args: xs }, w, span));
                }
                ast::Item::Type(_) => {
                    let Some(rec) = self.record_of(r, callee.span) else {
                        return error(span);
                    };
                    let fields = self.records[rec.0 as usize].fields.clone();
                    let refs: Vec<&str> = fields.iter().map(|(n, _)| n.as_str()).collect();
                    let types: Vec<Ty> = fields.iter().map(|(_, t)| t.clone()).collect();
                    let (slots, ok) = self.match_args(name, &refs, args, span);
                    let xs = self.lower_args(b, &slots, &types);
                    if !ok {
                        return error(span);
                    }
                    let w = self.width(&Ty::Record(rec));
                    return (Ty::Record(rec), fold(mk(ir::ExprKind::Pack(xs), w, span)));
                }
                item => {
                    let kind = item_kind(item);
                    let d = Diagnostic::new(
                        Code::WrongKindOfItem,
                        format!("`{name}` is a {kind}, not a function"),
                    )
                    .at(callee.span, "called here");
                    self.report(d);
                    return error(span);
                }
            }
        }
        let Some(&(_, func, params)) = BUILTINS.iter().find(|(n, _, _)| *n == name) else {
            let mut candidates = self.scope_names(b.file, |i| {
                matches!(i, ast::Item::Fn(_) | ast::Item::Type(_))
            });
            candidates.extend(BUILTINS.iter().map(|(n, _, _)| n.to_string()));
            let mut d = Diagnostic::new(Code::UnknownName, format!("unknown function `{name}`"))
                .at(callee.span, "not defined here");
            if let Some(help) = suggest::did_you_mean(name, candidates.iter().map(String::as_str)) {
                d = d.with_help(help);
            }
            self.report(d);
            for a in args {
                self.expr(b, &a.value);
            }
            return error(span);
        };
        let (slots, ok) = self.match_args(name, params, args, span);
        let want = if func == Builtin::RandomUnit {
            Ty::Int
        } else {
            Ty::Real
        };
        let types = vec![want; params.len()];
        let xs = self.lower_args(b, &slots, &types);
        if !ok {
            return error(span);
        }
        let (ty, width) = match func {
            Builtin::RandomUnit => match xs.first().and_then(scalar) {
                Some(n)
                    if n >= 1.0
                        && n.fract() == 0.0
                        && n <= f64::from(super::resolve::MAX_VECTOR_LEN) =>
                {
                    (Ty::Vector(n as u32), n as u32)
                }
                Some(n) if n > f64::from(super::resolve::MAX_VECTOR_LEN) => {
                    let d = Diagnostic::new(
                        Code::TypeMismatch,
                        format!(
                            "`random_unit` draws at most {} numbers, not {n}",
                            super::resolve::MAX_VECTOR_LEN
                        ),
                    )
                    .at(span, "too many elements");
                    self.report(d);
                    return error(span);
                }
                Some(_) => {
                    let d = Diagnostic::new(
                        Code::EmptyVector,
                        "`random_unit` needs a length of at least 1",
                    )
                    .at(span, "no elements");
                    self.report(d);
                    return error(span);
                }
                None => {
                    let d = Diagnostic::new(
                        Code::NotConstant,
                        "the length given to `random_unit` must be a constant",
                    )
                    .at(xs.first().map_or(span, |x| x.span), "computed at run time")
                    .with_help("write a number, as in `random_unit(3)`");
                    self.report(d);
                    return error(span);
                }
            },
            Builtin::Chance => (Ty::Bool, 1),
            _ => (Ty::Real, 1),
        };
        (
            ty,
            fold(mk(ir::ExprKind::Builtin { func, args: xs }, width, span)),
        )
    }

    fn method(
        &mut self,
        b: &mut Body,
        receiver: &'f ast::Expr,
        name: &'f ast::Ident,
        args: &'f [ast::Arg],
        span: Span,
    ) -> (Ty, ir::Expr) {
        if let ExprKind::Name(id) = &unparen(receiver).kind {
            let local = b.local(&id.name).is_some();
            // A ctrnn parameter of the running skill.
            if let (Mode::Skill(r), false) = (b.mode, local) {
                let sig = &self.skills[&r];
                let found = sig
                    .params
                    .iter()
                    .enumerate()
                    .find(|(_, p)| p.name == id.name)
                    .map(|(i, p)| (i, p.kind.clone(), p.span));
                if let Some((
                    index,
                    Some(ParamKind::Ctrnn {
                        inputs, outputs, ..
                    }),
                    pspan,
                )) = found
                {
                    if name.name != "settle" {
                        let what = format!("a `ctrnn` network (`{}`)", id.name);
                        return self.no_method(&what, name, &["settle"]);
                    }
                    let net = Network {
                        name: &id.name,
                        index: index as u32,
                        inputs,
                        outputs,
                        span: pspan,
                    };
                    return self.settle(b, net, args, span);
                }
            }
            if !local {
                if let Some(r) = self.scopes[b.file].names.get(&id.name).map(|(r, _)| *r) {
                    if matches!(self.item(r), ast::Item::Model(_)) {
                        self.lookup(b.file, &id.name);
                        if name.name != "classify" {
                            return self.no_method(
                                &format!("model `{}`", id.name),
                                name,
                                &["classify"],
                            );
                        }
                        let model = self.model_ids[&r];
                        let inputs = self.models[model.0 as usize].inputs;
                        let (slots, ok) = self.match_args("classify", &["input"], args, span);
                        let want = if inputs == 0 {
                            Ty::Error
                        } else {
                            Ty::Vector(inputs)
                        };
                        let mut xs = self.lower_args(b, &slots, &[want]);
                        let (true, Some(input)) = (ok, xs.pop()) else {
                            return error(span);
                        };
                        let kind = ir::ExprKind::Classify {
                            model,
                            input: Box::new(input),
                        };
                        return (Ty::Int, mk(kind, 1, span));
                    }
                }
            }
        }
        let (t, _) = self.expr(b, receiver);
        for a in args {
            self.expr(b, &a.value);
        }
        if t.is_quiet() {
            return error(span);
        }
        let what = format!("`{}`", self.ty_name(&t));
        self.no_method(&what, name, &[])
    }

    /// `brain.settle(input, steps: n)` on the running skill's network parameter.
    fn settle(
        &mut self,
        b: &mut Body,
        net: Network,
        args: &'f [ast::Arg],
        span: Span,
    ) -> (Ty, ir::Expr) {
        let (slots, ok) = self.match_args("settle", &["input", "steps"], args, span);
        let inputs = net.inputs;
        let mut input = None;
        if let Some(e) = slots[0] {
            let (t, x) = self.expr(b, e);
            match t {
                Ty::Vector(k) if k != inputs => {
                    let d = Diagnostic::new(
                        Code::SettleWidth,
                        format!(
                            "network `{}` takes {inputs} inputs, found `real[{k}]`",
                            net.name
                        ),
                    )
                    .at(e.span, format!("expected `real[{inputs}]`"))
                    .with_label(net.span, format!("declared with `inputs: {inputs}`"));
                    self.report(d);
                }
                t => {
                    self.expect(&Ty::Vector(inputs), &t, e.span, "the network's input");
                }
            }
            input = Some(x);
        }
        let mut steps = None;
        if let Some(e) = slots[1] {
            let (t, x) = self.expr(b, e);
            self.expect(&Ty::Int, &t, e.span, "the number of network updates");
            steps = Some(x);
        }
        let (true, Some(input), Some(steps)) = (ok, input, steps) else {
            return error(span);
        };
        let kind = ir::ExprKind::Settle {
            param: net.index,
            input: Box::new(input),
            steps: Box::new(steps),
        };
        (Ty::Vector(net.outputs), mk(kind, net.outputs, span))
    }

    fn no_method(&mut self, what: &str, name: &ast::Ident, known: &[&str]) -> (Ty, ir::Expr) {
        let mut d = Diagnostic::new(
            Code::UnknownMethod,
            format!("{what} has no method `{}`", name.name),
        )
        .at(name.span, "unknown method");
        d = match (
            suggest::did_you_mean(&name.name, known.iter().copied()),
            known,
        ) {
            (Some(h), _) => d.with_help(h),
            (None, [only]) => d.with_help(format!("its only method is `{only}`")),
            _ => d.with_note(
                "the methods are `settle` on `ctrnn` parameters and `classify` on models",
            ),
        };
        self.report(d);
        error(name.span)
    }

    fn if_expr(
        &mut self,
        b: &mut Body,
        cond: &'f ast::Expr,
        then_block: &'f ast::Block,
        else_branch: &'f Option<Box<ast::ElseBranch>>,
        span: Span,
    ) -> (Ty, ir::Expr) {
        let (ct, c) = self.expr(b, cond);
        self.expect(&Ty::Bool, &ct, cond.span, "an `if` condition");
        let (tt, mut tb) = self.block(b, then_block);
        if else_branch.is_none() {
            // Without `else` the `if` has no value: a tail value is evaluated and dropped.
            if let Some(tail) = tb.tail.take() {
                tb.stmts.push(ir::Stmt::Expr(*tail));
            }
        }
        let (et, eb) = match else_branch.as_deref() {
            None => (Ty::Unit, None),
            Some(ast::ElseBranch::Block(bl)) => {
                let (t, x) = self.block(b, bl);
                (t, Some(x))
            }
            Some(ast::ElseBranch::If(e)) => {
                let (t, x) = self.expr(b, e);
                (
                    t,
                    Some(ir::Block {
                        stmts: Vec::new(),
                        tail: Some(Box::new(x)),
                        span: e.span,
                    }),
                )
            }
        };
        let ty = if eb.is_none() {
            Ty::Unit
        } else {
            match tt.join(&et) {
                Some(t) => t,
                None => {
                    let d = Diagnostic::new(
                        Code::IncompatibleBranches,
                        format!(
                            "`if` and `else` have different types: `{}` and `{}`",
                            self.ty_name(&tt),
                            self.ty_name(&et)
                        ),
                    )
                    .at(span, "both branches must give the same type");
                    self.report(d);
                    Ty::Error
                }
            }
        };
        let w = self.width(&ty);
        (
            ty,
            mk(
                ir::ExprKind::If {
                    cond: Box::new(c),
                    then_block: tb,
                    else_block: eb,
                },
                w,
                span,
            ),
        )
    }

    /// A block's type is its tail's, `Never` if it always returns, else unit.
    pub(crate) fn block(&mut self, b: &mut Body, blk: &'f ast::Block) -> (Ty, ir::Block) {
        let mark = b.locals.len();
        let mut diverges = false;
        let mut stmts = Vec::new();
        for s in &blk.stmts {
            let (st, div) = self.stmt(b, s);
            stmts.extend(st);
            diverges |= div;
        }
        let (ty, tail) = match &blk.tail {
            Some(t) => {
                let (tt, tx) = self.expr(b, t);
                (if diverges { Ty::Never } else { tt }, Some(Box::new(tx)))
            }
            None => (if diverges { Ty::Never } else { Ty::Unit }, None),
        };
        b.locals.truncate(mark);
        (
            ty,
            ir::Block {
                stmts,
                tail,
                span: blk.span,
            },
        )
    }

    /// Lowers one statement; the flag says whether it always returns.
    fn stmt(&mut self, b: &mut Body, s: &'f ast::Stmt) -> (Option<ir::Stmt>, bool) {
        match s {
            ast::Stmt::Let {
                name,
                value,
                else_block: None,
                ..
            } => {
                let (t, x) = self.expr(b, value);
                if t == Ty::Unit {
                    let d = Diagnostic::new(Code::TypeMismatch, "expected a value, found `()`")
                        .at(value.span, "this has no value")
                        .with_help("give the `if` an `else` branch, or drop the `let`");
                    self.report(d);
                }
                let never = t == Ty::Never;
                let offset = b.alloc(self.width(&t));
                b.locals.push(Local {
                    name: name.name.clone(),
                    offset,
                    ty: t,
                });
                (Some(ir::Stmt::Let { offset, value: x }), never)
            }
            ast::Stmt::Let {
                name,
                value,
                else_block: Some(eb),
                ..
            } => {
                let slot = match &unparen(value).kind {
                    ExprKind::Name(id) => self.slot_ref(b, &id.name).map(|r| (id, r)),
                    _ => None,
                };
                let Some((id, r)) = slot else {
                    let (t, _) = self.expr(b, value);
                    self.block(b, eb);
                    if !t.is_quiet() {
                        let d = Diagnostic::new(
                            Code::TypeMismatch,
                            format!(
                                "expected a slot after `let ... =`, found `{}`",
                                self.ty_name(&t)
                            ),
                        )
                        .at(value.span, "this value is never empty")
                        .with_help(
                            "`let ... else` is for slots that may be empty; use a plain `let`",
                        );
                        self.report(d);
                    }
                    let offset = b.alloc(0);
                    b.locals.push(Local {
                        name: name.name.clone(),
                        offset,
                        ty: Ty::Error,
                    });
                    return (None, false);
                };
                let read = self.read_slot(b, id, r);
                let (et, eblk) = self.block(b, eb);
                if !et.is_quiet() {
                    let d = Diagnostic::new(
                        Code::LetElseFallsThrough,
                        "the `else` block of `let ... else` must end in `return`",
                    )
                    .at(end_span(eb.span), "the block can end here")
                    .with_help("end it with `return` and an outcome, as in `return failure`");
                    self.report(d);
                }
                let Some((slot, ty)) = read else {
                    let offset = b.alloc(0);
                    b.locals.push(Local {
                        name: name.name.clone(),
                        offset,
                        ty: Ty::Error,
                    });
                    return (None, false);
                };
                let offset = b.alloc(self.width(&ty));
                b.locals.push(Local {
                    name: name.name.clone(),
                    offset,
                    ty,
                });
                (
                    Some(ir::Stmt::LetElse {
                        offset,
                        slot,
                        else_block: eblk,
                    }),
                    false,
                )
            }
            ast::Stmt::Assign {
                target,
                value,
                span,
            } => (self.assign(b, target, value, *span), false),
            ast::Stmt::Return { value, span } => {
                let (t, x) = self.expr(b, value);
                match b.mode {
                    Mode::Skill(r) => {
                        if t != Ty::Outcome && !t.is_quiet() {
                            let outcomes = {
                                let sig = &self.skills[&r];
                                sig.wired
                                    .iter()
                                    .chain(&sig.exits)
                                    .map(|o| format!("`{o}`"))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            };
                            let d = Diagnostic::new(
                                Code::NotAnOutcome,
                                format!("a skill returns an outcome, found `{}`", self.ty_name(&t)),
                            )
                            .at(value.span, "not an outcome")
                            .with_help(format!("return one of {outcomes}"));
                            self.report(d);
                        }
                    }
                    Mode::Fn(id) => {
                        let ret = self.fns[id.0 as usize].ret.clone();
                        self.expect(&ret, &t, value.span, "the function's result");
                    }
                    _ => {
                        let d = Diagnostic::new(
                            Code::ReturnOutsideBody,
                            "`return` outside a skill or function body",
                        )
                        .at(*span, "nothing to return from")
                        .with_help("use an `if ... else` expression to choose a value");
                        self.report(d);
                    }
                }
                (Some(ir::Stmt::Return(x)), true)
            }
            ast::Stmt::Expr { expr, .. } => {
                let (t, x) = self.expr(b, expr);
                (Some(ir::Stmt::Expr(x)), t == Ty::Never)
            }
        }
    }

    fn assign(
        &mut self,
        b: &mut Body,
        target: &'f ast::Expr,
        value: &'f ast::Expr,
        span: Span,
    ) -> Option<ir::Stmt> {
        let place = self.place(b, target);
        let (vt, vx) = self.expr(b, value);
        let place = place?;
        let label = format!("assigned to a `{}`", self.ty_name(&place.ty));
        if !self.expect(&place.ty, &vt, value.span, &label) {
            return None;
        }
        Some(match place.root {
            Root::Slot(slot) => ir::Stmt::WriteSlot { slot, value: vx },
            Root::Local => ir::Stmt::Store {
                base: Base::Local,
                offset: place.offset,
                index: place.index,
                value: vx,
                span,
            },
            Root::World => ir::Stmt::Store {
                base: Base::World,
                offset: place.offset,
                index: place.index,
                value: vx,
                span,
            },
        })
    }

    fn not_assignable(&mut self, span: Span, msg: String, help: &str) -> Option<Place> {
        let d = Diagnostic::new(Code::NotAssignable, msg)
            .at(span, "cannot be assigned")
            .with_help(help);
        self.report(d);
        None
    }

    fn place(&mut self, b: &mut Body, e: &'f ast::Expr) -> Option<Place> {
        match &e.kind {
            ExprKind::Paren(inner) => self.place(b, inner),
            ExprKind::Name(id) => {
                let n = id.name.as_str();
                if let Some(l) = b.local(n) {
                    return Some(Place {
                        root: Root::Local,
                        offset: l.offset,
                        ty: l.ty.clone(),
                        index: None,
                    });
                }
                if let Mode::Skill(r) = b.mode {
                    let sig = &self.skills[&r];
                    if sig.params.iter().any(|p| p.name == n) {
                        return self.not_assignable(
                            id.span,
                            format!("parameter `{n}` cannot be assigned"),
                            "copy it into a local with `let`",
                        );
                    }
                    if sig.has_outcome(n) {
                        return self.not_assignable(
                            id.span,
                            format!("outcome `{n}` cannot be assigned"),
                            "return it, or make it the body's last value",
                        );
                    }
                }
                if let FieldLookup::Found { offset, ty } = self.world_field(b, n, id.span) {
                    if !matches!(b.mode, Mode::Skill(_)) {
                        let d = Diagnostic::new(Code::WorldAssignOutsideSkill, format!("world field `{n}` is assigned outside a skill body"))
                            .at(id.span, "assigned here")
                            .with_help("only skills change the world; compute the value in the initialiser instead");
                        self.report(d);
                        return None;
                    }
                    return Some(Place {
                        root: Root::World,
                        offset,
                        ty,
                        index: None,
                    });
                }
                if let Some(r) = self.scopes[b.file].names.get(n).map(|(r, _)| *r) {
                    match self.item(r) {
                        ast::Item::Slot(_) => {
                            self.lookup(b.file, n);
                            let slot = self.slot_ids[&r];
                            let ty = self.slots[slot.0 as usize].ty.clone();
                            match b.mode {
                                Mode::Skill(s) if self.skills[&s].writes.contains(&slot) => {
                                    return Some(Place {
                                        root: Root::Slot(slot),
                                        offset: 0,
                                        ty,
                                        index: None,
                                    })
                                }
                                Mode::Skill(s) => {
                                    let skill = self.skills[&s].name.clone();
                                    let d = Diagnostic::new(Code::SlotNotWritten, format!("skill `{skill}` writes slot `{n}` without declaring it"))
                                        .at(id.span, "written here")
                                        .with_help(format!("add `writes {n}` to the signature of `{skill}`"));
                                    self.report(d);
                                }
                                _ => {
                                    let d = Diagnostic::new(
                                        Code::SlotNotWritten,
                                        format!("slot `{n}` is written outside a skill body"),
                                    )
                                    .at(id.span, "written here")
                                    .with_help(
                                        "only skills that declare `writes` can write a slot",
                                    );
                                    self.report(d);
                                }
                            }
                            return None;
                        }
                        item => {
                            self.lookup(b.file, n);
                            let kind = item_kind(item);
                            return self.not_assignable(
                                id.span,
                                format!("{kind} `{n}` cannot be assigned"),
                                "assign to a local, a world field or a slot",
                            );
                        }
                    }
                }
                // Unknown, or a world field of a world not in scope: let `name` explain.
                self.name(b, id);
                None
            }
            ExprKind::Field { expr, name } => {
                let p = self.place(b, expr)?;
                if let Root::Slot(_) = p.root {
                    return self.not_assignable(
                        e.span,
                        "part of a slot cannot be assigned".into(),
                        "build the whole value in a local, then write the slot",
                    );
                }
                let (offset, ty) = self.field_of(&p.ty, name)?;
                Some(Place {
                    root: p.root,
                    offset: p.offset + offset,
                    ty,
                    index: None,
                })
            }
            ExprKind::Index { expr, index } => {
                let p = self.place(b, expr)?;
                let (it, ix) = self.expr(b, index);
                if let Root::Slot(_) = p.root {
                    return self.not_assignable(
                        e.span,
                        "part of a slot cannot be assigned".into(),
                        "build the whole value in a local, then write the slot",
                    );
                }
                let len = self.vector_of(&p.ty, expr.span)?;
                self.expect(&Ty::Int, &it, index.span, "an index is an `int`");
                match self.const_index(&ix, len, index.span) {
                    Some(Some(i)) => Some(Place {
                        root: p.root,
                        offset: p.offset + i,
                        ty: Ty::Real,
                        index: None,
                    }),
                    Some(None) => None,
                    None => Some(Place {
                        root: p.root,
                        offset: p.offset,
                        ty: Ty::Real,
                        index: Some((ix, len)),
                    }),
                }
            }
            _ => self.not_assignable(
                e.span,
                "this expression cannot be assigned".into(),
                "assign to a local, a world field or a slot",
            ),
        }
    }

    /// The value of a constant, computed on first use.
    pub(crate) fn const_value(&mut self, r: ItemRef) -> Option<(Ty, Vec<f64>)> {
        let ast::Item::Const(c) = self.item(r) else {
            return None;
        };
        match self.consts.get(&r) {
            Some(super::resolve::ConstState::Done(v)) => return v.clone(),
            Some(super::resolve::ConstState::InProgress) => {
                let d = Diagnostic::new(
                    Code::NotConstant,
                    format!("constant `{}` depends on itself", c.name.name),
                )
                .at(c.name.span, "its value uses itself");
                self.report(d);
                return None;
            }
            None => {}
        }
        self.consts
            .insert(r, super::resolve::ConstState::InProgress);
        let mut b = Body::new(r.file, Mode::Const);
        let (mut t, x) = self.expr(&mut b, &c.value);
        if let Some(te) = &c.ty {
            let want = self.resolve_type(r.file, te);
            if self.expect(&want, &t, c.value.span, "the declared type") && !t.is_quiet() {
                t = want;
            }
        }
        let result = match (&x.kind, t.is_quiet()) {
            (_, true) => None,
            (ir::ExprKind::Const(v), false) => Some((t, v.clone())),
            _ => {
                let d = Diagnostic::new(
                    Code::NotConstant,
                    format!(
                        "the value of constant `{}` is not known before the run",
                        c.name.name
                    ),
                )
                .at(c.value.span, "computed at run time")
                .with_help(
                    "constants may use numbers, other constants, arithmetic and math functions",
                );
                self.report(d);
                None
            }
        };
        self.consts
            .insert(r, super::resolve::ConstState::Done(result.clone()));
        result
    }

    pub(crate) fn lower_fn(
        &mut self,
        id: FnId,
        f: &'f ast::FnItem,
    ) -> (ir::Function, Vec<(FnId, Span)>) {
        let sig = &self.fns[id.0 as usize];
        let r = sig.item;
        let params = sig.params.clone();
        let ret = sig.ret.clone();
        let name = sig.name.clone();
        let mut b = Body::new(r.file, Mode::Fn(id));
        for (pname, pty) in &params {
            let offset = b.alloc(self.width(pty));
            b.locals.push(Local {
                name: pname.clone(),
                offset,
                ty: pty.clone(),
            });
        }
        let params_width = b.n_locals;
        let (t, body) = self.block(&mut b, &f.body);
        if t == Ty::Unit && ret != Ty::Unit {
            let d = Diagnostic::new(
                Code::TypeMismatch,
                format!(
                    "function `{name}` must give a `{}`, but its body has no final value",
                    self.ty_name(&ret)
                ),
            )
            .at(end_span(f.body.span), "the body ends here")
            .with_help("end the body with the value to return");
            self.report(d);
        } else if let Some(tail) = &f.body.tail {
            self.expect(&ret, &t, tail.span, "the function's result");
        }
        let func = ir::Function {
            name,
            params_width,
            n_locals: b.n_locals,
            body,
            span: f.span,
        };
        (func, b.calls)
    }

    pub(crate) fn lower_world(&mut self, r: ItemRef, w: &'f ast::WorldItem) -> ir::World {
        let mut b = Body::new(r.file, Mode::World { world: r, drawn: 0 });
        let mut stmts = Vec::new();
        let mut rejects = Vec::new();
        let mut next = 0;
        let total = self.worlds[&r].fields.len();
        for m in &w.members {
            match m {
                ast::WorldMember::Field {
                    name, init, span, ..
                } => {
                    let sig = &self.worlds[&r];
                    let field = sig
                        .fields
                        .get(next)
                        .filter(|f| f.name == name.name)
                        .map(|f| (f.offset, f.ty.clone()));
                    b.mode = Mode::World {
                        world: r,
                        drawn: next,
                    };
                    let (t, x) = self.expr(&mut b, init);
                    // A duplicate field was reported already; its initialiser is still checked.
                    let Some((offset, ty)) = field else { continue };
                    next += 1;
                    let label = format!("field `{}` is a `{}`", name.name, self.ty_name(&ty));
                    self.expect(&ty, &t, init.span, &label);
                    stmts.push(ir::Stmt::Store {
                        base: Base::World,
                        offset,
                        index: None,
                        value: x,
                        span: *span,
                    });
                }
                ast::WorldMember::Reject { cond, .. } => {
                    b.mode = Mode::World {
                        world: r,
                        drawn: total,
                    };
                    let (t, x) = self.expr(&mut b, cond);
                    self.expect(&Ty::Bool, &t, cond.span, "`reject if` needs a condition");
                    rejects.push(x);
                }
            }
        }
        let sig = &self.worlds[&r];
        ir::World {
            name: sig.name.clone(),
            width: sig.width,
            layout: sig.layout.clone(),
            init: ir::Block {
                stmts,
                tail: None,
                span: w.span,
            },
            n_locals: b.n_locals,
            rejects,
            span: w.span,
        }
    }

    pub(crate) fn lower_skill(&mut self, r: ItemRef, s: &'f ast::SkillItem) -> ir::Skill {
        let mut b = Body::new(r.file, Mode::Skill(r));
        let body = match &s.body {
            Some(blk) => {
                let (t, x) = self.block(&mut b, blk);
                match t {
                    Ty::Outcome | Ty::Never | Ty::Error => {}
                    Ty::Unit => {
                        let d = Diagnostic::new(Code::MissingOutcome, format!("skill `{}` can end without an outcome", s.name.name))
                            .at(end_span(blk.span), "the body can reach its end here")
                            .with_help("end the body with an outcome, as in `success`, or `return` one on every path");
                        self.report(d);
                    }
                    t => {
                        let span = blk.tail.as_ref().map_or(blk.span, |e| e.span);
                        let d = Diagnostic::new(
                            Code::NotAnOutcome,
                            format!("a skill ends with an outcome, found `{}`", self.ty_name(&t)),
                        )
                        .at(span, "not an outcome")
                        .with_help("end the body with one of the skill's outcomes");
                        self.report(d);
                    }
                }
                x
            }
            None => ir::Block {
                stmts: Vec::new(),
                tail: None,
                span: s.span,
            },
        };
        let sig = &self.skills[&r];
        let params = sig
            .params
            .iter()
            .map(|p| ir::Param {
                name: p.name.clone(),
                kind: p.kind.clone().unwrap_or(ParamKind::Real {
                    len: 0,
                    lo: 0.0,
                    hi: 1.0,
                }),
                offset: p.offset,
            })
            .collect();
        let (wired_names, exit_names) = (sig.wired.clone(), sig.exits.clone());
        let (reads, writes, name) = (sig.reads.clone(), sig.writes.clone(), sig.name.clone());
        let wired = wired_names.iter().map(|o| self.intern_outcome(o)).collect();
        let exits = exit_names.iter().map(|o| self.intern_outcome(o)).collect();
        ir::Skill {
            name,
            params,
            wired,
            exits,
            reads,
            writes,
            n_locals: b.n_locals,
            body: ir::SkillImpl::Body(body),
            span: s.span,
        }
    }

    pub(crate) fn lower_reward(&mut self, r: ItemRef, w: &'f ast::RewardItem) -> ir::Reward {
        let mut b = Body::new(r.file, Mode::Reward);
        let (t, x) = self.expr(&mut b, &w.value);
        self.expect(&Ty::Real, &t, w.value.span, "a reward is a `real`");
        ir::Reward {
            name: w.name.name.clone(),
            n_locals: b.n_locals,
            body: x,
            span: w.span,
        }
    }
}

//! Expressions: literals, names, unary and binary operators, `??`, fields,
//! indexing and `if`, each checked and lowered in one step.

use super::fold::{fold, is_const, konst, scalar};
use super::{error, mk, unparen, Body, FieldLookup, Mode};
use crate::check::ir::ops::bool_f;
use crate::check::ir::{self, Base, BinOp, UnOp};
use crate::check::limits::MAX_VALUE_WIDTH;
use crate::check::resolve::{item_kind, Checker};
use crate::check::suggest;
use crate::check::ty::Ty;
use crate::diag::{Code, Diagnostic};
use crate::fsa::ParamKind;
use crate::source::Span;
use crate::syntax::ast::{self, BinaryOp, ExprKind, UnaryOp};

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

impl<'f> Checker<'f> {
    pub(crate) fn expr(&mut self, b: &mut Body, e: &'f ast::Expr) -> (Ty, ir::Expr) {
        let span = e.span;
        match &e.kind {
            ExprKind::Num(n) => {
                let v = n.text.parse::<f64>().unwrap_or(f64::NAN);
                let ty = if crate::check::resolve::is_int_literal(n) {
                    if let Some(d) = super::exact::literal(n, span) {
                        self.report(d);
                        return error(span);
                    }
                    Ty::Int
                } else {
                    Ty::Real
                };
                (ty, konst(vec![v], span))
            }
            ExprKind::Bool(v) => (Ty::Bool, konst(vec![bool_f(*v)], span)),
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
                // Numbers make a `real[N]` as before arrays of any type (an
                // `int[N]` when all are ints); other elements share one type.
                let mut elem: Option<Ty> = None;
                for el in elems {
                    let (t, x) = self.expr(b, el);
                    ok &= !t.is_quiet();
                    match elem.as_ref().map(|e| e.join(&t)) {
                        _ if t.is_quiet() => {}
                        None => elem = Some(t),
                        Some(Some(j)) => elem = Some(j),
                        Some(None) => {
                            let first = elem.clone().unwrap_or(Ty::Error);
                            let label = format!(
                                "array elements share one type: `{}`",
                                self.ty_name(&first)
                            );
                            self.expect(&first, &t, el.span, &label);
                            ok = false;
                        }
                    }
                    parts.push(x);
                }
                let elem = elem.unwrap_or(Ty::Error);
                if ok && matches!(elem, Ty::Unit | Ty::Str | Ty::Outcome) {
                    let d = Diagnostic::new(
                        Code::TypeMismatch,
                        format!("an array of `{}`", self.ty_name(&elem)),
                    )
                    .at(span, "arrays hold numbers, `bool`s, records or arrays");
                    self.report(d);
                    ok = false;
                }
                if !ok {
                    // One wrong element is one mistake; the vector itself is not reported again.
                    return error(span);
                }
                if parts.len() > MAX_VALUE_WIDTH as usize {
                    let d = Diagnostic::new(
                        Code::ValueTooWide,
                        format!(
                            "a vector of {} elements, more than {MAX_VALUE_WIDTH}",
                            parts.len()
                        ),
                    )
                    .at(span, "too many elements")
                    .with_help("a value is copied whole at every step; use a shorter vector");
                    self.report(d);
                    return error(span);
                }
                let n = parts.len() as u32;
                let ty = Ty::array(elem, n);
                if let Some(d) = self.too_wide(&ty, span) {
                    self.report(d);
                    return error(span);
                }
                let w = self.width(&ty);
                (ty, fold(mk(ir::ExprKind::Pack(parts), w, span)))
            }
            ExprKind::Fill { value, count } => self.fill(b, value, count, span),
            ExprKind::Unary { op, expr } => {
                let (t, x) = self.expr(b, expr);
                if let (UnaryOp::Neg, Some((el, n))) = (op, t.elements()) {
                    if el.is_numeric() {
                        // `-a` on an array is `a * -1`, element by element (the same bits).
                        let m = mk(
                            ir::ExprKind::Binary {
                                op: BinOp::Mul,
                                lhs: Box::new(x),
                                rhs: Box::new(konst(vec![-1.0], span)),
                            },
                            n,
                            span,
                        );
                        return (t, fold(m));
                    }
                }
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
                if let Some(v) = self.enum_variant(b, expr, name) {
                    return v;
                }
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
                let Some((elem, len)) = self.array_of(&t, expr.span) else {
                    return error(span);
                };
                self.expect(&Ty::Int, &it, index.span, "an index is an `int`");
                let w = self.width(&elem);
                match self.const_index(&ix, &t, len, index.span) {
                    Some(Some(i)) => (
                        elem,
                        fold(mk(
                            ir::ExprKind::Extract {
                                expr: Box::new(x),
                                offset: i * w,
                            },
                            w,
                            span,
                        )),
                    ),
                    Some(None) => error(span),
                    None => (
                        elem,
                        mk(
                            ir::ExprKind::Index {
                                expr: Box::new(x),
                                index: Box::new(ix),
                            },
                            w,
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

    /// The element type and length of an array type; reports indexing anything else.
    pub(super) fn array_of(&mut self, t: &Ty, span: Span) -> Option<(Ty, u32)> {
        match t.elements() {
            Some(el) => Some(el),
            None if t.is_quiet() => None,
            None => {
                let d = Diagnostic::new(
                    Code::NotIndexable,
                    format!("`{}` cannot be indexed", self.ty_name(t)),
                )
                .at(span, "not an array")
                .with_help("only arrays (`real[N]`, `int[N]`, `Toy[N]`, ...) have elements");
                self.report(d);
                None
            }
        }
    }

    /// E0217 for a type wider than one value may be (array literals and fills).
    pub(super) fn too_wide(&self, t: &Ty, span: Span) -> Option<Diagnostic> {
        let size = t.size(&self.records);
        (size > MAX_VALUE_WIDTH).then(|| {
            Diagnostic::new(
                Code::ValueTooWide,
                format!("an array of {size} numbers, more than {MAX_VALUE_WIDTH}"),
            )
            .at(span, "too many elements")
            .with_help("a value is copied whole at every step; use a shorter array")
        })
    }

    /// `[value; count]`: `count` copies of `value`; `count` is an `int` constant.
    fn fill(
        &mut self,
        b: &mut Body,
        value: &'f ast::Expr,
        count: &'f ast::Expr,
        span: Span,
    ) -> (Ty, ir::Expr) {
        let (vt, vx) = self.expr(b, value);
        let (ct, cx) = self.expr(b, count);
        if vt.is_quiet() || ct.is_quiet() {
            return error(span);
        }
        if matches!(vt, Ty::Unit | Ty::Str | Ty::Outcome) {
            let d = Diagnostic::new(
                Code::TypeMismatch,
                format!("an array of `{}`", self.ty_name(&vt)),
            )
            .at(
                value.span,
                "arrays hold numbers, `bool`s, records or arrays",
            );
            self.report(d);
            return error(span);
        }
        let n = match scalar(&cx) {
            Some(n) if ct == Ty::Int && n >= 1.0 && n <= f64::from(MAX_VALUE_WIDTH) => n as u32,
            found => {
                let what = match found {
                    Some(v) if ct == Ty::Int => format!("{v}"),
                    Some(_) => format!("a `{}`", self.ty_name(&ct)),
                    None => "computed at run time".into(),
                };
                let d = Diagnostic::new(
                    Code::ArrayLenNotConstant,
                    format!("the length of `[v; N]` must be an `int` constant from 1 to {MAX_VALUE_WIDTH}"),
                )
                .at(count.span, what)
                .with_help("write a number or an `int` constant, as in `[false; N_TOYS]`");
                self.report(d);
                return error(span);
            }
        };
        let ty = Ty::array(vt, n);
        if let Some(d) = self.too_wide(&ty, span) {
            self.report(d);
            return error(span);
        }
        let w = self.width(&ty);
        // The value is computed once into a local of its width (which the
        // frame and call-chain bounds count), then copied `n` times by one
        // `Fill` node: the IR does not grow with `n`.
        let ew = vx.width;
        let offset = b.alloc(ew);
        if is_const(&vx) {
            return (
                ty,
                mk(
                    ir::ExprKind::Fill {
                        value: Box::new(vx),
                        count: n,
                    },
                    w,
                    span,
                ),
            );
        }
        let load = mk(
            ir::ExprKind::Load {
                base: Base::Local,
                offset,
            },
            ew,
            value.span,
        );
        let fill = ir::ExprKind::Fill {
            value: Box::new(load),
            count: n,
        };
        let block = ir::Block {
            stmts: vec![ir::Stmt::Let { offset, value: vx }],
            tail: Some(Box::new(mk(fill, w, span))),
            span,
        };
        (ty, mk(ir::ExprKind::Block(block), w, span))
    }

    /// `Some(Some(i))` for a valid constant index, `Some(None)` for a reported
    /// out-of-bounds one, `None` when the index is computed at run time.
    pub(super) fn const_index(
        &mut self,
        ix: &ir::Expr,
        t: &Ty,
        len: u32,
        span: Span,
    ) -> Option<Option<u32>> {
        let v = scalar(ix)?;
        if v >= 0.0 && v < len as f64 && v.fract() == 0.0 {
            return Some(Some(v as u32));
        }
        let d = Diagnostic::new(
            Code::IndexOutOfBounds,
            format!("index {v} is out of bounds for `{}`", self.ty_name(t)),
        )
        .at(span, "no such element")
        .with_help(format!("indices run from 0 to {}", len.saturating_sub(1)));
        self.report(d);
        Some(None)
    }

    /// Offset and type of a record field; reports non-records and unknown fields.
    pub(super) fn field_of(&mut self, t: &Ty, name: &ast::Ident) -> Option<(u32, Ty)> {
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
        let arith = matches!(
            op,
            BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div | BinaryOp::Rem
        );
        if arith && (lt.elements().is_some() || rt.elements().is_some()) {
            return self.array_arith(op, (lt, l, lhs.span), (rt, r, rhs.span), span);
        }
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
        if ty == Ty::Int {
            if let Some(d) = super::exact::folded(bop, &l, &r, span) {
                self.report(d);
                return error(span);
            }
        }
        // An `int / int` beside a `real` is truncated before it meets it.
        self.warn_int_division(&rt, &lt, lhs);
        self.warn_int_division(&lt, &rt, rhs);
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

    /// Arithmetic on arrays of numbers: `a + b` and `a - b` element by
    /// element (one length), `a * k`, `k * a` and `a / k` by a number.
    fn array_arith(
        &mut self,
        op: BinaryOp,
        (lt, l, ls): (Ty, ir::Expr, Span),
        (rt, r, rs): (Ty, ir::Expr, Span),
        span: Span,
    ) -> (Ty, ir::Expr) {
        let sym = op.as_str();
        // Only one-level arrays of numbers take part.
        let numeric = |t: &Ty| match t.elements() {
            Some((e, n)) if e.is_numeric() => Some((e, n)),
            _ => None,
        };
        for (t, s) in [(&lt, ls), (&rt, rs)] {
            if !t.is_quiet() && !t.is_numeric() && numeric(t).is_none() {
                let d = Diagnostic::new(
                    Code::TypeMismatch,
                    format!(
                        "expected numbers or an array of numbers, found `{}`",
                        self.ty_name(t)
                    ),
                )
                .at(s, format!("`{sym}` needs numbers"));
                self.report(d);
                return error(span);
            }
        }
        if lt.is_quiet() || rt.is_quiet() {
            return error(span);
        }
        let (le, re) = (numeric(&lt), numeric(&rt));
        let n = match (op, &le, &re) {
            (BinaryOp::Add | BinaryOp::Sub, Some((_, n)), Some((_, m))) if n == m => *n,
            (BinaryOp::Add | BinaryOp::Sub, Some((_, n)), Some((_, m))) => {
                let d = Diagnostic::new(
                    Code::ArrayLenMismatch,
                    format!("`{sym}` on arrays of different lengths, {n} and {m}"),
                )
                .at(ls, format!("{n} elements"))
                .with_label(rs, format!("{m} elements"))
                .with_help("add and subtract arrays of one length");
                self.report(d);
                return error(span);
            }
            (BinaryOp::Mul, Some((_, n)), None) | (BinaryOp::Mul, None, Some((_, n))) => *n,
            (BinaryOp::Div, Some((_, n)), None) => *n,
            _ => {
                let d = Diagnostic::new(
                    Code::TypeMismatch,
                    format!(
                        "cannot apply `{sym}` to `{}` and `{}`",
                        self.ty_name(&lt),
                        self.ty_name(&rt)
                    ),
                )
                .at(span, "not an array operation")
                .with_help(
                    "arrays take `+` and `-` with an array of their length, `*` and `/` by a number; use `dot(a, b)` for the dot product",
                );
                self.report(d);
                return error(span);
            }
        };
        // An `int` result only for ints throughout (and never for `/`, which divides as reals).
        let all_int = [&lt, &rt]
            .iter()
            .all(|t| **t == Ty::Int || numeric(t).is_some_and(|(e, _)| e == Ty::Int));
        let elem = if all_int && op != BinaryOp::Div {
            Ty::Int
        } else {
            Ty::Real
        };
        let x = mk(
            ir::ExprKind::Binary {
                op: bin_op(op),
                lhs: Box::new(l),
                rhs: Box::new(r),
            },
            n,
            span,
        );
        (Ty::array(elem, n), x)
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

    /// `Side.left`: the variant's index, when `Side` names an enum and no
    /// value (a local or a world field hides the item).
    fn enum_variant(
        &mut self,
        b: &mut Body,
        expr: &'f ast::Expr,
        name: &'f ast::Ident,
    ) -> Option<(Ty, ir::Expr)> {
        let ExprKind::Name(n) = &expr.kind else {
            return None;
        };
        if b.local(&n.name).is_some()
            || !matches!(self.world_field(b, &n.name, n.span), FieldLookup::None)
        {
            return None;
        }
        let r = self.lookup(b.file, &n.name)?;
        let ast::Item::Enum(e) = self.item(r) else {
            return None;
        };
        let span = expr.span.to(name.span);
        let Some(k) = e.variants.iter().position(|v| v.name == name.name) else {
            let mut d = Diagnostic::new(
                Code::UnknownVariant,
                format!("`{}` has no variant `{}`", e.name.name, name.name),
            )
            .at(name.span, "not a variant");
            let names = e.variants.iter().map(|v| v.name.as_str());
            d = match suggest::did_you_mean(&name.name, names) {
                Some(h) => d.with_help(h),
                None => d.with_help(format!(
                    "`{}` is one of {}",
                    e.name.name,
                    e.variants
                        .iter()
                        .map(|v| format!("`{}`", v.name))
                        .collect::<Vec<_>>()
                        .join(", ")
                )),
            };
            self.report(d);
            return Some(error(span));
        };
        Some((
            super::super::resolve::enum_ty(e),
            konst(vec![k as f64], span),
        ))
    }

    pub(super) fn name(&mut self, b: &mut Body, id: &'f ast::Ident) -> (Ty, ir::Expr) {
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
                    Some(k @ (ParamKind::Int { .. } | ParamKind::Bool)) => {
                        let ty = if matches!(k, ParamKind::Bool) {
                            Ty::Bool
                        } else {
                            Ty::Int
                        };
                        let load = ir::ExprKind::Load {
                            base: Base::Param,
                            offset: p.offset,
                        };
                        (ty, mk(load, 1, span))
                    }
                    Some(ParamKind::Choice { name, variants }) => {
                        let ty = Ty::Enum(std::sync::Arc::new(crate::check::ty::EnumTy {
                            name: name.clone(),
                            variants: variants.clone(),
                        }));
                        let load = ir::ExprKind::Load {
                            base: Base::Param,
                            offset: p.offset,
                        };
                        (ty, mk(load, 1, span))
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
        // The least item that declares the field: `min` makes the map's order irrelevant.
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
        } else if matches!(b.mode, Mode::Skill(_) | Mode::Reward | Mode::Monitor) {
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
        if !self.may_be_lost(b.file, n) {
            self.report(d);
        }
        error(span)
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
}

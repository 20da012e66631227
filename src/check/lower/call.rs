//! Calls: of functions, of record types (constructors) and of builtins (the
//! table `BUILTINS`), argument matching, and the methods `settle` and `classify`.

use super::fold::{fold, konst, scalar};
use super::{error, mk, unparen, Body, Mode};
use crate::check::ir::{self, Builtin};
use crate::check::resolve::{item_kind, Checker};
use crate::check::suggest;
use crate::check::ty::Ty;
use crate::diag::{Code, Diagnostic};
use crate::fsa::ParamKind;
use crate::source::Span;
use crate::syntax::ast::{self, ExprKind};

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
    ("uniform_int", Builtin::UniformInt, &["lo", "hi"]),
    ("round", Builtin::Round, &["x"]),
];

/// The builtins over whole arrays and the conversions, typed in `array_call`:
/// name, IR builtin (`None`: no run-time work) and parameter names. `min`
/// and `max` with one argument are `MinOf` and `MaxOf`.
const ARRAY_BUILTINS: &[(&str, Option<Builtin>, &[&str])] = &[
    ("len", None, &["a"]),
    ("sum", Some(Builtin::Sum), &["a"]),
    ("min", Some(Builtin::MinOf), &["a"]),
    ("max", Some(Builtin::MaxOf), &["a"]),
    ("argmin", Some(Builtin::ArgMin), &["a"]),
    ("argmax", Some(Builtin::ArgMax), &["a"]),
    ("any", Some(Builtin::Any), &["a"]),
    ("all", Some(Builtin::All), &["a"]),
    ("count", Some(Builtin::Count), &["a"]),
    ("dot", Some(Builtin::Dot), &["a", "b"]),
    ("norm", Some(Builtin::Norm), &["v"]),
    ("int", Some(Builtin::Trunc), &["x"]),
    ("real", None, &["x"]),
];

impl<'f> Checker<'f> {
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
                self.warn_int_division(want, &t, e);
                let label = format!("expected `{}`", self.ty_name(want));
                self.expect(want, &t, e.span, &label);
                out.push(x);
            }
        }
        out
    }

    pub(super) fn call(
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
        let one_arg = args.len() == 1 && args[0].name.is_none();
        if let Some(&(_, func, params)) = ARRAY_BUILTINS
            .iter()
            .find(|(n, _, _)| *n == name && (one_arg || !matches!(*n, "min" | "max")))
        {
            return self.array_call(b, name, func, params, args, span);
        }
        let Some(&(_, func, params)) = BUILTINS.iter().find(|(n, _, _)| *n == name) else {
            let mut candidates = self.scope_names(b.file, |i| {
                matches!(i, ast::Item::Fn(_) | ast::Item::Type(_))
            });
            candidates.extend(BUILTINS.iter().map(|(n, _, _)| n.to_string()));
            candidates.extend(ARRAY_BUILTINS.iter().map(|(n, _, _)| n.to_string()));
            let mut d = Diagnostic::new(Code::UnknownName, format!("unknown function `{name}`"))
                .at(callee.span, "not defined here");
            if let Some(help) = suggest::did_you_mean(name, candidates.iter().map(String::as_str)) {
                d = d.with_help(help);
            }
            if !self.is_lost(b.file, name) {
                self.report(d);
            }
            for a in args {
                self.expr(b, &a.value);
            }
            return error(span);
        };
        let (slots, ok) = self.match_args(name, params, args, span);
        let want = if matches!(func, Builtin::RandomUnit | Builtin::UniformInt) {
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
                        && n <= f64::from(crate::check::resolve::MAX_VECTOR_LEN) =>
                {
                    (Ty::Vector(n as u32), n as u32)
                }
                Some(n) if n > f64::from(crate::check::resolve::MAX_VECTOR_LEN) => {
                    let d = Diagnostic::new(
                        Code::TypeMismatch,
                        format!(
                            "`random_unit` draws at most {} numbers, not {n}",
                            crate::check::resolve::MAX_VECTOR_LEN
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
            Builtin::UniformInt | Builtin::Round => (Ty::Int, 1),
            _ => (Ty::Real, 1),
        };
        (
            ty,
            fold(mk(ir::ExprKind::Builtin { func, args: xs }, width, span)),
        )
    }

    /// A builtin over arrays (`len`, `sum`, ...) or a conversion (`int`, `real`).
    fn array_call(
        &mut self,
        b: &mut Body,
        name: &str,
        func: Option<Builtin>,
        params: &[&str],
        args: &'f [ast::Arg],
        span: Span,
    ) -> (Ty, ir::Expr) {
        let (slots, ok) = self.match_args(name, params, args, span);
        let mut typed = Vec::new();
        for e in slots.iter().flatten() {
            let (t, x) = self.expr(b, e);
            typed.push((t, x, e.span));
        }
        if !ok || typed.iter().any(|(t, _, _)| t.is_quiet()) {
            return error(span);
        }
        // The conversions take one number.
        if matches!(name, "int" | "real") {
            let (t, x, s) = typed.swap_remove(0);
            if !t.is_numeric() {
                self.expect(&Ty::Real, &t, s, &format!("`{name}` converts a number"));
                return error(span);
            }
            return match func {
                Some(f) => (
                    Ty::Int,
                    fold(mk(
                        ir::ExprKind::Builtin {
                            func: f,
                            args: vec![x],
                        },
                        1,
                        span,
                    )),
                ),
                // `real(i)`: the same number, typed `real`.
                None => (Ty::Real, x),
            };
        }
        let mut elems = Vec::new();
        for (t, _, s) in &typed {
            let Some((e, n)) = t.elements() else {
                let d = Diagnostic::new(
                    Code::TypeMismatch,
                    format!("`{name}` takes an array, found `{}`", self.ty_name(t)),
                )
                .at(*s, "not an array");
                self.report(d);
                return error(span);
            };
            elems.push((e, n));
        }
        let Some(func) = func else {
            // `len(a)`: known from the type.
            return (Ty::Int, konst(vec![f64::from(elems[0].1)], span));
        };
        let (elem, n) = elems[0].clone();
        let want_bool = matches!(func, Builtin::Any | Builtin::All | Builtin::Count);
        let fits = if want_bool {
            elem == Ty::Bool
        } else {
            elem.is_numeric()
        };
        if !fits {
            let want = if want_bool { "`bool`s" } else { "numbers" };
            let d = Diagnostic::new(
                Code::TypeMismatch,
                format!(
                    "`{name}` takes an array of {want}, found `{}`",
                    self.ty_name(&typed[0].0)
                ),
            )
            .at(typed[0].2, format!("expected an array of {want}"));
            self.report(d);
            return error(span);
        }
        if func == Builtin::Dot {
            let (e2, m) = elems[1].clone();
            if !e2.is_numeric() || m != n {
                let d = Diagnostic::new(
                    Code::ArrayLenMismatch,
                    format!(
                        "`dot` takes two arrays of numbers of one length, found `{}` and `{}`",
                        self.ty_name(&typed[0].0),
                        self.ty_name(&typed[1].0)
                    ),
                )
                .at(typed[1].2, format!("expected `real[{n}]`"));
                self.report(d);
                return error(span);
            }
        }
        let ty = match func {
            Builtin::Any | Builtin::All => Ty::Bool,
            Builtin::ArgMin | Builtin::ArgMax | Builtin::Count => Ty::Int,
            Builtin::Sum | Builtin::MinOf | Builtin::MaxOf if elem == Ty::Int => Ty::Int,
            _ => Ty::Real,
        };
        let xs = typed.into_iter().map(|(_, x, _)| x).collect();
        (ty, mk(ir::ExprKind::Builtin { func, args: xs }, 1, span))
    }

    pub(super) fn method(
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
}

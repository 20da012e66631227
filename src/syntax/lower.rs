//! Lowering: pest pairs to the owned `ast::File`, then ExprIds in pre-order.
//!
//! The one place pest spans become `Span`s. Binary operators arrive flat and
//! are combined here by precedence with an explicit stack; prefix, postfix
//! and `else if` chains are folded in loops. Every expression carries its
//! tree depth while it is built, so a tree deeper than [`MAX_TREE_DEPTH`] is
//! refused (E0002) before anything recursive walks it.

use super::ast::*;
use super::grammar::Rule;
use crate::diag::{Code, Diagnostic};
use crate::source::{SourceId, Span};
use pest::iterators::Pair;

/// The deepest expression tree accepted; later phases recurse over trees.
pub(crate) const MAX_TREE_DEPTH: u32 = 512;

type P<'i> = Pair<'i, Rule>;

/// Lowering stopped: the tree is too deep.
pub(crate) struct Abort(pub Diagnostic);

type R<T> = Result<T, Abort>;

pub(crate) struct Lower<'t> {
    source: SourceId,
    text: &'t str,
    /// The comments of the text, to trim them off span ends.
    comments: &'t [Comment],
    pub diagnostics: Vec<Diagnostic>,
}

/// An expression with the depth of its tree.
type D = (Expr, u32);

fn expr(kind: ExprKind, span: Span) -> Expr {
    Expr {
        id: ExprId(0),
        kind,
        span,
    }
}

impl<'t> Lower<'t> {
    pub fn new(source: SourceId, text: &'t str, comments: &'t [Comment]) -> Lower<'t> {
        Lower {
            source,
            text,
            comments,
            diagnostics: Vec::new(),
        }
    }

    /// The span of a pair without the whitespace and comments pest lets a rule
    /// swallow after its last token (an optional repetition skips them first).
    fn span(&self, p: &P) -> Span {
        let s = p.as_span();
        let start = s.start();
        let bytes = self.text.as_bytes();
        let mut end = s.end();
        loop {
            while end > start && matches!(bytes.get(end - 1), Some(b' ' | b'\t' | b'\r' | b'\n')) {
                end -= 1;
            }
            let i = self
                .comments
                .partition_point(|c| (c.span.end as usize) < end);
            match self.comments.get(i) {
                Some(c) if c.span.end as usize == end && c.span.start as usize >= start => {
                    end = c.span.start as usize
                }
                _ => break,
            }
        }
        Span::new(self.source, start, end)
    }

    fn ident(&self, p: P) -> Ident {
        Ident {
            name: p.as_str().to_string(),
            span: self.span(&p),
        }
    }

    fn check_depth(&self, depth: u32, span: Span) -> R<()> {
        if depth > MAX_TREE_DEPTH {
            return Err(Abort(
                Diagnostic::new(Code::NestingTooDeep, "expression nested too deeply")
                    .at(
                        span,
                        format!("this expression is more than {MAX_TREE_DEPTH} levels deep"),
                    )
                    .with_help("split the expression with `let` statements or helper functions"),
            ));
        }
        Ok(())
    }

    /// A number literal; refuses spellings that do not fit (E0003) but keeps them in the tree.
    fn num(&mut self, p: P) -> Num {
        let text = p.as_str().to_string();
        let span = self.span(&p);
        let digits = text.trim_start_matches('-');
        let is_int = !digits.contains(['.', 'e', 'E']);
        if is_int {
            if text.parse::<i64>().is_err() {
                self.diagnostics.push(
                    Diagnostic::new(Code::InvalidNumber, format!("integer `{text}` is too large"))
                        .at(span, "does not fit in a 64-bit integer")
                        .with_help("integers lie between -9223372036854775808 and 9223372036854775807; write a real such as `1e20` for larger values"),
                );
            }
        } else if !text.parse::<f64>().is_ok_and(f64::is_finite) {
            self.diagnostics.push(
                Diagnostic::new(Code::InvalidNumber, format!("number `{text}` is too large"))
                    .at(span, "does not fit in a real (64-bit float)")
                    .with_help("the largest real is about 1.8e308"),
            );
        }
        Num { text, span }
    }

    pub fn file(&mut self, p: P) -> R<File> {
        let span = self.span(&p);
        let mut items = Vec::new();
        for c in p.into_inner() {
            let item = match c.as_rule() {
                Rule::project_item => Item::Project(self.project_item(c)),
                Rule::use_item => Item::Use(self.use_item(c)),
                Rule::const_item => Item::Const(self.const_item(c)?),
                Rule::type_item => Item::Type(self.type_item(c)),
                Rule::enum_item => Item::Enum(self.enum_item(c)),
                Rule::fn_item => Item::Fn(self.fn_item(c)?),
                Rule::world_item => Item::World(self.world_item(c)?),
                Rule::slot_item => Item::Slot(self.slot_item(c)),
                Rule::skill_item => Item::Skill(self.skill_item(c)?),
                Rule::model_item => {
                    let (name, value, span) = self.named_value(c)?;
                    Item::Model(ModelItem { name, value, span })
                }
                Rule::reward_item => {
                    let kind = match c.clone().into_inner().next().map(|k| k.as_rule()) {
                        Some(Rule::kw_cost) => RewardKind::Cost,
                        Some(Rule::kw_metric) => RewardKind::Metric,
                        _ => RewardKind::Reward,
                    };
                    let (name, value, span) = self.named_value(c)?;
                    Item::Reward(RewardItem {
                        kind,
                        name,
                        value,
                        span,
                    })
                }
                Rule::evolve_item => Item::Evolve(self.evolve_item(c)?),
                Rule::fsa_item => Item::Fsa(self.fsa_item(c)),
                Rule::property_item => Item::Property(self.property_item(c)?),
                _ => continue,
            };
            items.push(item);
        }
        Ok(File { items, span })
    }

    fn project_item(&mut self, p: P) -> ProjectItem {
        let span = self.span(&p);
        let mut item = ProjectItem {
            path: String::new(),
            path_span: span,
            span,
        };
        for c in p.into_inner() {
            if c.as_rule() == Rule::string {
                item.path_span = self.span(&c);
                let body = c.into_inner().next().map_or("", |b| b.as_str());
                item.path = unescape(body);
            }
        }
        item
    }

    fn use_item(&mut self, p: P) -> UseItem {
        let span = self.span(&p);
        let mut item = UseItem {
            path: Vec::new(),
            names: Vec::new(),
            braced: false,
            span,
        };
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::use_path => item.path = c.into_inner().map(|i| self.ident(i)).collect(),
                Rule::use_names => {
                    item.braced = true;
                    item.names = c.into_inner().map(|i| self.ident(i)).collect();
                }
                Rule::ident => item.names.push(self.ident(c)),
                _ => {}
            }
        }
        item
    }

    fn const_item(&mut self, p: P) -> R<ConstItem> {
        let span = self.span(&p);
        let (mut name, mut ty, mut value) = (None, None, None);
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => name = Some(self.ident(c)),
                Rule::type_expr => ty = Some(self.type_expr(c)),
                Rule::expr => value = Some(self.expr(c)?.0),
                _ => {}
            }
        }
        Ok(ConstItem {
            name: name.unwrap_or_else(|| missing(span)),
            ty,
            value: value.unwrap_or_else(|| hole(span)),
            span,
        })
    }

    fn named_value(&mut self, p: P) -> R<(Ident, Expr, Span)> {
        let span = self.span(&p);
        let (mut name, mut value) = (None, None);
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => name = Some(self.ident(c)),
                Rule::expr => value = Some(self.expr(c)?.0),
                _ => {}
            }
        }
        Ok((
            name.unwrap_or_else(|| missing(span)),
            value.unwrap_or_else(|| hole(span)),
            span,
        ))
    }

    fn enum_item(&mut self, p: P) -> EnumItem {
        let span = self.span(&p);
        let mut idents = p
            .into_inner()
            .filter(|c| c.as_rule() == Rule::ident)
            .map(|c| self.ident(c));
        let name = idents.next().unwrap_or_else(|| missing(span));
        EnumItem {
            name,
            variants: idents.collect(),
            span,
        }
    }

    fn type_item(&mut self, p: P) -> TypeItem {
        let span = self.span(&p);
        let mut name = None;
        let mut fields = Vec::new();
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => name = Some(self.ident(c)),
                Rule::field_decl => fields.push(self.field_decl(c)),
                _ => {}
            }
        }
        TypeItem {
            name: name.unwrap_or_else(|| missing(span)),
            fields,
            span,
        }
    }

    fn field_decl(&mut self, p: P) -> FieldDecl {
        let (name, ty, span) = self.named_type(p);
        FieldDecl { name, ty, span }
    }

    /// `name: type` (a record field, a slot).
    fn named_type(&mut self, p: P) -> (Ident, TypeExpr, Span) {
        let span = self.span(&p);
        let (mut name, mut ty) = (None, None);
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => name = Some(self.ident(c)),
                Rule::type_expr => ty = Some(self.type_expr(c)),
                _ => {}
            }
        }
        (
            name.unwrap_or_else(|| missing(span)),
            ty.unwrap_or(TypeExpr::Real(span)),
            span,
        )
    }

    fn type_expr(&mut self, p: P) -> TypeExpr {
        let span = self.span(&p);
        let mut inner = p.into_inner();
        let Some(c) = inner.next() else {
            return TypeExpr::Real(span);
        };
        let bspan = self.span(&c);
        let elem = match c.as_rule() {
            Rule::kw_int => TypeExpr::Int(bspan),
            Rule::kw_bool => TypeExpr::Bool(bspan),
            Rule::ident => TypeExpr::Named(self.ident(c)),
            _ => TypeExpr::Real(bspan),
        };
        let mut dims = Vec::new();
        for d in inner.filter(|d| d.as_rule() == Rule::array_len) {
            let dspan = self.span(&d);
            dims.push(match d.into_inner().next() {
                Some(n) if n.as_rule() == Rule::integer => ArrayLen::Num(self.num(n)),
                Some(n) => ArrayLen::Const(self.ident(n)),
                None => ArrayLen::Num(Num {
                    text: "0".into(),
                    span: dspan,
                }),
            });
        }
        // `real[3]` is the paper's vector, as before arrays of any type.
        match (elem, dims.len()) {
            (elem, 0) => elem,
            (TypeExpr::Real(_), 1) if matches!(dims[0], ArrayLen::Num(_)) => match dims.pop() {
                Some(ArrayLen::Num(len)) => TypeExpr::Vector { len, span },
                _ => TypeExpr::Real(span),
            },
            (elem, _) => TypeExpr::Array {
                elem: Box::new(elem),
                dims,
                span,
            },
        }
    }

    fn fn_item(&mut self, p: P) -> R<FnItem> {
        let span = self.span(&p);
        let (mut name, mut ret, mut body) = (None, None, None);
        let mut params = Vec::new();
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => name = Some(self.ident(c)),
                Rule::field_decl => params.push(self.field_decl(c)),
                Rule::type_expr => ret = Some(self.type_expr(c)),
                Rule::block => body = Some(self.block(c)?.0),
                _ => {}
            }
        }
        Ok(FnItem {
            name: name.unwrap_or_else(|| missing(span)),
            params,
            ret: ret.unwrap_or(TypeExpr::Real(span)),
            body: body.unwrap_or_else(|| empty_block(span)),
            span,
        })
    }

    fn world_item(&mut self, p: P) -> R<WorldItem> {
        let span = self.span(&p);
        let mut name = None;
        let mut members = Vec::new();
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => name = Some(self.ident(c)),
                Rule::world_field => {
                    let mspan = self.span(&c);
                    let (mut fname, mut ty, mut init) = (None, None, None);
                    for f in c.into_inner() {
                        match f.as_rule() {
                            Rule::ident => fname = Some(self.ident(f)),
                            Rule::type_expr => ty = Some(self.type_expr(f)),
                            Rule::expr => init = Some(self.expr(f)?.0),
                            _ => {}
                        }
                    }
                    members.push(WorldMember::Field {
                        name: fname.unwrap_or_else(|| missing(mspan)),
                        ty: ty.unwrap_or(TypeExpr::Real(mspan)),
                        init: init.unwrap_or_else(|| hole(mspan)),
                        span: mspan,
                    });
                }
                Rule::reject_member => {
                    let mspan = self.span(&c);
                    let mut cond = None;
                    for f in c.into_inner() {
                        if f.as_rule() == Rule::expr {
                            cond = Some(self.expr(f)?.0);
                        }
                    }
                    members.push(WorldMember::Reject {
                        cond: cond.unwrap_or_else(|| hole(mspan)),
                        span: mspan,
                    });
                }
                _ => {}
            }
        }
        Ok(WorldItem {
            name: name.unwrap_or_else(|| missing(span)),
            members,
            span,
        })
    }

    fn slot_item(&mut self, p: P) -> SlotItem {
        let (name, ty, span) = self.named_type(p);
        SlotItem { name, ty, span }
    }

    fn skill_item(&mut self, p: P) -> R<SkillItem> {
        let span = self.span(&p);
        let mut skill = SkillItem {
            robot: false,
            name: missing(span),
            params: Vec::new(),
            reads: Vec::new(),
            writes: Vec::new(),
            outcomes: Vec::new(),
            body: None,
            span,
        };
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::kw_robot => skill.robot = true,
                Rule::ident => skill.name = self.ident(c),
                Rule::skill_params => {
                    for sp in c.into_inner().filter(|i| i.as_rule() == Rule::skill_param) {
                        skill.params.push(self.skill_param(sp));
                    }
                }
                Rule::reads_clause => {
                    skill.reads = c
                        .into_inner()
                        .filter(|i| i.as_rule() == Rule::ident)
                        .map(|i| self.ident(i))
                        .collect()
                }
                Rule::writes_clause => {
                    skill.writes = c
                        .into_inner()
                        .filter(|i| i.as_rule() == Rule::ident)
                        .map(|i| self.ident(i))
                        .collect()
                }
                Rule::outcome_decl => {
                    let ospan = self.span(&c);
                    let mut exit = false;
                    let mut name = missing(ospan);
                    for o in c.into_inner() {
                        match o.as_rule() {
                            Rule::kw_exit => exit = true,
                            Rule::ident => name = self.ident(o),
                            _ => {}
                        }
                    }
                    skill.outcomes.push(OutcomeDecl {
                        name,
                        exit,
                        span: ospan,
                    });
                }
                Rule::block => skill.body = Some(self.block(c)?.0),
                _ => {}
            }
        }
        Ok(skill)
    }

    fn skill_param(&mut self, p: P) -> SkillParam {
        let span = self.span(&p);
        let mut name = missing(span);
        let mut ty = None;
        for c in p.into_inner() {
            let tspan = self.span(&c);
            match c.as_rule() {
                Rule::ident => name = self.ident(c),
                Rule::real_param => {
                    let range = c.into_inner().find(|i| i.as_rule() == Rule::range);
                    let range = self.range_opt(range, tspan);
                    ty = Some(ParamTy::Real { range, span: tspan });
                }
                Rule::vector_param => {
                    let mut len = Num {
                        text: "0".into(),
                        span: tspan,
                    };
                    let mut range = None;
                    for i in c.into_inner() {
                        match i.as_rule() {
                            Rule::integer => len = self.num(i),
                            Rule::range => range = Some(i),
                            _ => {}
                        }
                    }
                    let range = self.range_opt(range, tspan);
                    ty = Some(ParamTy::Vector {
                        len,
                        range,
                        span: tspan,
                    });
                }
                Rule::int_param => {
                    let range = c.into_inner().find(|i| i.as_rule() == Rule::range);
                    let range = self.range_opt(range, tspan);
                    ty = Some(ParamTy::Int { range, span: tspan });
                }
                Rule::bool_param => ty = Some(ParamTy::Bool { span: tspan }),
                Rule::named_param => {
                    let name = c
                        .into_inner()
                        .next()
                        .map_or_else(|| missing(tspan), |i| self.ident(i));
                    ty = Some(ParamTy::Named { name, span: tspan });
                }
                Rule::kind_param => {
                    let mut kind = missing(tspan);
                    let mut args = Vec::new();
                    for i in c.into_inner() {
                        match i.as_rule() {
                            Rule::ident => kind = self.ident(i),
                            Rule::kind_arg => args.push(self.kind_arg(i)),
                            _ => {}
                        }
                    }
                    ty = Some(ParamTy::Kind {
                        kind,
                        args,
                        span: tspan,
                    });
                }
                _ => {}
            }
        }
        let ty = ty.unwrap_or_else(|| ParamTy::Kind {
            kind: missing(span),
            args: Vec::new(),
            span,
        });
        SkillParam { name, ty, span }
    }

    fn kind_arg(&mut self, p: P) -> KindArg {
        let span = self.span(&p);
        let mut name = missing(span);
        let mut value = KindValue::Num(Num {
            text: "0".into(),
            span,
        });
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => name = self.ident(c),
                Rule::range => value = KindValue::Range(self.range(c)),
                Rule::signed_number => value = KindValue::Num(self.num(c)),
                _ => {}
            }
        }
        KindArg { name, value, span }
    }

    fn range_opt(&mut self, p: Option<P>, span: Span) -> RangeLit {
        match p {
            Some(p) => self.range(p),
            None => RangeLit {
                lo: Num {
                    text: "0".into(),
                    span,
                },
                hi: Num {
                    text: "0".into(),
                    span,
                },
                span,
            },
        }
    }

    fn range(&mut self, p: P) -> RangeLit {
        let span = self.span(&p);
        let mut nums = p.into_inner().map(|n| self.num(n));
        let lo = nums.next().unwrap_or(Num {
            text: "0".into(),
            span,
        });
        let hi = nums.next().unwrap_or(Num {
            text: "0".into(),
            span,
        });
        RangeLit { lo, hi, span }
    }

    fn evolve_item(&mut self, p: P) -> R<EvolveItem> {
        let span = self.span(&p);
        let mut name = missing(span);
        let mut settings = Vec::new();
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => name = self.ident(c),
                Rule::setting => {
                    let sspan = self.span(&c);
                    let mut key = missing(sspan);
                    let mut values = Vec::new();
                    for i in c.into_inner() {
                        match i.as_rule() {
                            Rule::word => key = self.ident(i),
                            Rule::expr => values.push(self.expr(i)?.0),
                            _ => {}
                        }
                    }
                    settings.push(Setting {
                        key,
                        values,
                        span: sspan,
                    });
                }
                _ => {}
            }
        }
        Ok(EvolveItem {
            name,
            settings,
            span,
        })
    }

    fn fsa_item(&mut self, p: P) -> FsaItem {
        let span = self.span(&p);
        let mut fsa = FsaItem {
            name: missing(span),
            outcomes: Vec::new(),
            start: missing(span),
            limit: None,
            reward: None,
            success: Vec::new(),
            satisfies: Vec::new(),
            states: Vec::new(),
            span,
        };
        let mut named = false;
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident if !named => {
                    fsa.name = self.ident(c);
                    named = true;
                }
                Rule::ident => fsa.outcomes.push(self.ident(c)),
                Rule::start_decl => {
                    if let Some(i) = c.into_inner().find(|i| i.as_rule() == Rule::ident) {
                        fsa.start = self.ident(i);
                    }
                }
                Rule::limit_decl => {
                    if let Some(i) = c.into_inner().find(|i| i.as_rule() == Rule::integer) {
                        fsa.limit = Some(self.num(i));
                    }
                }
                Rule::fsa_reward => {
                    if let Some(i) = c.into_inner().find(|i| i.as_rule() == Rule::ident) {
                        fsa.reward = Some(self.ident(i));
                    }
                }
                Rule::fsa_success => {
                    for i in c.into_inner().filter(|i| i.as_rule() == Rule::ident) {
                        fsa.success.push(self.ident(i));
                    }
                }
                Rule::fsa_satisfies => {
                    for i in c.into_inner().filter(|i| i.as_rule() == Rule::ident) {
                        fsa.satisfies.push(self.ident(i));
                    }
                }
                Rule::state_decl => fsa.states.push(self.state_decl(c)),
                _ => {}
            }
        }
        fsa
    }

    fn property_item(&mut self, p: P) -> R<PropertyItem> {
        let span = self.span(&p);
        let mut item = PropertyItem {
            name: missing(span),
            warn: false,
            formula: Formula {
                kind: FormulaKind::Const(true),
                span,
            },
            span,
        };
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::kw_warn => item.warn = true,
                Rule::ident => item.name = self.ident(c),
                Rule::ltl => item.formula = self.ltl(c)?.0,
                _ => {}
            }
        }
        Ok(item)
    }

    /// A formula: operands and binary operators arrive flat and are combined
    /// by precedence on an explicit stack (right-associative within a level,
    /// as `a implies b implies c` reads); parentheses recurse, bounded by the
    /// bracket nesting limit.
    fn ltl(&mut self, p: P) -> R<(Formula, u32)> {
        fn prec(op: LtlBinary) -> u8 {
            match op {
                LtlBinary::Implies => 1,
                LtlBinary::Or => 2,
                LtlBinary::And => 3,
                LtlBinary::Until | LtlBinary::Before => 4,
            }
        }
        fn join(lhs: (Formula, u32), op: LtlBinary, rhs: (Formula, u32)) -> (Formula, u32) {
            let span = lhs.0.span.to(rhs.0.span);
            let depth = lhs.1.max(rhs.1) + 1;
            (
                Formula {
                    kind: FormulaKind::Binary {
                        op,
                        lhs: Box::new(lhs.0),
                        rhs: Box::new(rhs.0),
                    },
                    span,
                },
                depth,
            )
        }
        let span = self.span(&p);
        let mut operands: Vec<(Formula, u32)> = Vec::new();
        let mut ops: Vec<LtlBinary> = Vec::new();
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ltl_unary => operands.push(self.ltl_unary(c)?),
                Rule::ltl_binop => {
                    let op = match c.as_str() {
                        "and" => LtlBinary::And,
                        "or" => LtlBinary::Or,
                        "implies" => LtlBinary::Implies,
                        "until" => LtlBinary::Until,
                        _ => LtlBinary::Before,
                    };
                    // Left operands of a strictly tighter operator are
                    // complete; an equal one stays (right-associative).
                    while let Some(&top) = ops.last() {
                        if prec(top) <= prec(op) {
                            break;
                        }
                        ops.pop();
                        let rhs = operands.pop();
                        let lhs = operands.pop();
                        if let (Some(l), Some(r)) = (lhs, rhs) {
                            let j = join(l, top, r);
                            self.check_formula_depth(&j)?;
                            operands.push(j);
                        }
                    }
                    ops.push(op);
                }
                _ => {}
            }
        }
        while let Some(top) = ops.pop() {
            let rhs = operands.pop();
            let lhs = operands.pop();
            if let (Some(l), Some(r)) = (lhs, rhs) {
                let j = join(l, top, r);
                self.check_formula_depth(&j)?;
                operands.push(j);
            }
        }
        Ok(operands.pop().unwrap_or((
            Formula {
                kind: FormulaKind::Const(true),
                span,
            },
            1,
        )))
    }

    fn check_formula_depth(&self, f: &(Formula, u32)) -> R<()> {
        self.check_depth(f.1, f.0.span)
    }

    fn ltl_unary(&mut self, p: P) -> R<(Formula, u32)> {
        let span = self.span(&p);
        let mut prefixes = Vec::new();
        let mut primary = None;
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ltl_prefix => {
                    let start = self.span(&c);
                    let Some(inner) = c.into_inner().next() else {
                        continue;
                    };
                    let op = match inner.as_rule() {
                        Rule::ltl_within => {
                            let n = inner.into_inner().find(|i| i.as_rule() == Rule::integer);
                            let n = match n {
                                Some(n) => self.num(n),
                                None => Num {
                                    text: "1".into(),
                                    span: start,
                                },
                            };
                            LtlUnary::Within(n)
                        }
                        _ => match inner.as_str() {
                            "not" => LtlUnary::Not,
                            "always" => LtlUnary::Always,
                            "eventually" => LtlUnary::Eventually,
                            "never" => LtlUnary::Never,
                            "next" => LtlUnary::Next,
                            _ => LtlUnary::WeakNext,
                        },
                    };
                    prefixes.push((op, start));
                }
                _ => primary = Some(self.ltl_primary(c)?),
            }
        }
        let (mut f, mut depth) = primary.unwrap_or((
            Formula {
                kind: FormulaKind::Const(true),
                span,
            },
            1,
        ));
        while let Some((op, start)) = prefixes.pop() {
            let span = start.to(f.span);
            depth += 1;
            f = Formula {
                kind: FormulaKind::Unary {
                    op,
                    operand: Box::new(f),
                },
                span,
            };
            self.check_depth(depth, span)?;
        }
        Ok((f, depth))
    }

    fn ltl_primary(&mut self, p: P) -> R<(Formula, u32)> {
        let span = self.span(&p);
        let rule = p.as_rule();
        let text = p.as_str().to_string();
        let mut inner = p.into_inner();
        let kind = match rule {
            Rule::ltl_paren => {
                let Some(body) = inner.find(|i| i.as_rule() == Rule::ltl) else {
                    return Ok((
                        Formula {
                            kind: FormulaKind::Const(true),
                            span,
                        },
                        1,
                    ));
                };
                let (f, depth) = self.ltl(body)?;
                return Ok((
                    Formula {
                        kind: FormulaKind::Paren(Box::new(f)),
                        span,
                    },
                    depth + 1,
                ));
            }
            Rule::ltl_step => {
                let mut op = String::from("==");
                let mut n = Num {
                    text: "0".into(),
                    span,
                };
                for i in inner {
                    match i.as_rule() {
                        Rule::ltl_cmp => op = i.as_str().to_string(),
                        Rule::integer => n = self.num(i),
                        _ => {}
                    }
                }
                FormulaKind::Step { op, n }
            }
            Rule::ltl_state => FormulaKind::State(
                inner
                    .filter(|i| i.as_rule() == Rule::ident)
                    .map(|i| self.ident(i))
                    .collect(),
            ),
            Rule::ltl_exit => match inner.find(|i| i.as_rule() == Rule::ident) {
                Some(i) => FormulaKind::Exit(self.ident(i)),
                None => FormulaKind::Exit(missing(span)),
            },
            Rule::ltl_world => match inner.find(|i| i.as_rule() == Rule::expr) {
                Some(e) => {
                    let (e, depth) = self.expr(e)?;
                    self.check_depth(depth + 1, span)?;
                    return Ok((
                        Formula {
                            kind: FormulaKind::World(Box::new(e)),
                            span,
                        },
                        depth + 1,
                    ));
                }
                None => FormulaKind::Const(true),
            },
            Rule::ltl_const => match text.as_str() {
                "true" => FormulaKind::Const(true),
                "false" => FormulaKind::Const(false),
                _ => FormulaKind::Timeout,
            },
            _ => {
                let mut names = inner.filter(|i| i.as_rule() == Rule::ident);
                let skill = names
                    .next()
                    .map_or_else(|| missing(span), |i| self.ident(i));
                let outcome = names.next().map(|i| self.ident(i));
                FormulaKind::Atom { skill, outcome }
            }
        };
        Ok((Formula { kind, span }, 1))
    }

    fn state_decl(&mut self, p: P) -> StateDecl {
        let span = self.span(&p);
        let mut idents = Vec::new();
        let mut args = Vec::new();
        let mut transitions = Vec::new();
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => idents.push(self.ident(c)),
                Rule::state_args => {
                    for a in c.into_inner().filter(|i| i.as_rule() == Rule::state_arg) {
                        args.push(self.state_arg(a));
                    }
                }
                Rule::transition => {
                    let tspan = self.span(&c);
                    let mut outcome = None;
                    let mut target = None;
                    for t in c.into_inner() {
                        match t.as_rule() {
                            Rule::ident if outcome.is_none() => outcome = Some(self.ident(t)),
                            Rule::ident => target = Some(Target::State(self.ident(t))),
                            Rule::exit_target => {
                                if let Some(i) = t.into_inner().find(|i| i.as_rule() == Rule::ident)
                                {
                                    target = Some(Target::Exit(self.ident(i)));
                                }
                            }
                            _ => {}
                        }
                    }
                    transitions.push(Transition {
                        outcome: outcome.unwrap_or_else(|| missing(tspan)),
                        target: target.unwrap_or_else(|| Target::State(missing(tspan))),
                        span: tspan,
                    });
                }
                _ => {}
            }
        }
        let mut idents = idents.into_iter();
        let name = idents.next().unwrap_or_else(|| missing(span));
        let skill = idents.next().unwrap_or_else(|| missing(span));
        StateDecl {
            name,
            skill,
            args,
            transitions,
            span,
        }
    }

    fn state_arg(&mut self, p: P) -> Arg {
        let span = self.span(&p);
        let mut name = None;
        let mut value = hole(span);
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::ident => name = Some(self.ident(c)),
                Rule::signed_number => {
                    let n = self.num(c);
                    let nspan = n.span;
                    value = expr(ExprKind::Num(n), nspan);
                }
                Rule::bool_lit => {
                    let bspan = self.span(&c);
                    value = expr(ExprKind::Bool(c.as_str() == "true"), bspan);
                }
                Rule::variant_value => {
                    let vspan = self.span(&c);
                    let mut names = c.into_inner().map(|i| self.ident(i));
                    let first = names.next().unwrap_or_else(|| missing(vspan));
                    value = match names.next() {
                        Some(variant) => expr(
                            ExprKind::Field {
                                expr: Box::new(expr(ExprKind::Name(first.clone()), first.span)),
                                name: variant,
                            },
                            vspan,
                        ),
                        None => expr(ExprKind::Name(first), vspan),
                    };
                }
                Rule::gene_list => {
                    let lspan = self.span(&c);
                    let genes = c
                        .into_inner()
                        .map(|g| {
                            let n = self.num(g);
                            let nspan = n.span;
                            expr(ExprKind::Num(n), nspan)
                        })
                        .collect();
                    value = expr(ExprKind::Vector(genes), lspan);
                }
                _ => {}
            }
        }
        Arg { name, value, span }
    }

    // ------------------------------------------------------------ bodies

    /// A block and its depth.
    fn block(&mut self, p: P) -> R<(Block, u32)> {
        let span = self.span(&p);
        let mut stmts = Vec::new();
        let mut depth = 0;
        for c in p.into_inner() {
            let sspan = self.span(&c);
            let stmt = match c.as_rule() {
                Rule::let_stmt => {
                    let mut name = missing(sspan);
                    let mut value = None;
                    let mut else_block = None;
                    for i in c.into_inner() {
                        match i.as_rule() {
                            Rule::ident => name = self.ident(i),
                            Rule::expr => {
                                let (e, d) = self.expr(i)?;
                                depth = depth.max(d);
                                value = Some(e);
                            }
                            Rule::block => {
                                let (b, d) = self.block(i)?;
                                depth = depth.max(d);
                                else_block = Some(b);
                            }
                            _ => {}
                        }
                    }
                    Stmt::Let {
                        name,
                        value: value.unwrap_or_else(|| hole(sspan)),
                        else_block,
                        span: sspan,
                    }
                }
                Rule::for_stmt => {
                    let mut var = missing(sspan);
                    let mut parts = Vec::with_capacity(2);
                    let mut body = empty_block(sspan);
                    for i in c.into_inner() {
                        match i.as_rule() {
                            Rule::ident => var = self.ident(i),
                            Rule::binary => {
                                let (e, d) = self.binary(i)?;
                                depth = depth.max(d);
                                parts.push(e);
                            }
                            Rule::block => {
                                let (b, d) = self.block(i)?;
                                depth = depth.max(d);
                                body = b;
                            }
                            _ => {}
                        }
                    }
                    let mut parts = parts.into_iter();
                    Stmt::For {
                        var,
                        iter: parts.next().unwrap_or_else(|| hole(sspan)),
                        hi: parts.next(),
                        body,
                        span: sspan,
                    }
                }
                Rule::break_stmt => Stmt::Break(sspan),
                Rule::continue_stmt => Stmt::Continue(sspan),
                Rule::return_stmt => {
                    let mut value = hole(sspan);
                    for i in c.into_inner() {
                        if i.as_rule() == Rule::expr {
                            let (e, d) = self.expr(i)?;
                            depth = depth.max(d);
                            value = e;
                        }
                    }
                    Stmt::Return { value, span: sspan }
                }
                Rule::expr_stmt => {
                    let mut exprs = Vec::with_capacity(2);
                    for i in c.into_inner() {
                        if i.as_rule() == Rule::expr {
                            let (e, d) = self.expr(i)?;
                            depth = depth.max(d);
                            exprs.push(e);
                        }
                    }
                    let mut exprs = exprs.into_iter();
                    let first = exprs.next().unwrap_or_else(|| hole(sspan));
                    match exprs.next() {
                        Some(value) => {
                            if !is_place(&first) {
                                self.diagnostics.push(
                                    Diagnostic::new(
                                        Code::SyntaxError,
                                        "expected a name, a field or an element before `=`",
                                    )
                                    .at(first.span, "this cannot be assigned to")
                                    .with_help("assign to a world field, a slot or a `let` name, e.g. `robot.x = 1` or `goal[0] = 1`; compare with `==`"),
                                );
                            }
                            Stmt::Assign {
                                target: first,
                                value,
                                span: sspan,
                            }
                        }
                        None => Stmt::Expr {
                            expr: first,
                            span: sspan,
                        },
                    }
                }
                _ => continue,
            };
            stmts.push(stmt);
        }
        // The last statement, if it is an expression, is the block's value.
        let tail = match stmts.last() {
            Some(Stmt::Expr { .. }) => match stmts.pop() {
                Some(Stmt::Expr { expr, .. }) => Some(Box::new(expr)),
                _ => None,
            },
            _ => None,
        };
        Ok((Block { stmts, tail, span }, depth + 1))
    }

    fn span_dummy(&self) -> Span {
        Span::new(self.source, 0, 0)
    }

    fn index(&mut self, p: P) -> R<D> {
        let span = self.span(&p);
        match p.into_inner().find(|i| i.as_rule() == Rule::expr) {
            Some(e) => self.expr(e),
            None => Ok((hole(span), 1)),
        }
    }

    // ------------------------------------------------------------ expressions

    pub fn expr(&mut self, p: P) -> R<D> {
        let span = self.span(&p);
        let Some(c) = p.into_inner().next() else {
            return Ok((hole(span), 1));
        };
        match c.as_rule() {
            Rule::if_expr => self.if_expr(c),
            Rule::binary => self.binary(c),
            _ => Ok((hole(span), 1)),
        }
    }

    fn if_expr(&mut self, p: P) -> R<D> {
        let span = self.span(&p);
        // (start of the `if`, condition, block) for `if` and each `else if`.
        let mut arms: Vec<(u32, Expr, Block)> = Vec::new();
        let mut else_block = None;
        let mut depth = 0;
        let mut arm_start = span.start;
        let mut cond = None;
        let mut after_else = false;
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::else_if => {
                    arm_start = c
                        .clone()
                        .into_inner()
                        .find(|i| i.as_rule() == Rule::kw_if)
                        .map_or(self.span(&c).start, |i| self.span(&i).start);
                }
                Rule::kw_else => after_else = true,
                Rule::expr => {
                    let (e, d) = self.expr(c)?;
                    depth = depth.max(d);
                    cond = Some(e);
                }
                Rule::block => {
                    let (b, d) = self.block(c)?;
                    depth = depth.max(d);
                    if after_else {
                        else_block = Some(b);
                    } else {
                        let cond = cond.take().unwrap_or_else(|| hole(span));
                        arms.push((arm_start, cond, b));
                    }
                }
                _ => {}
            }
        }
        // Fold from the last arm outwards: `else if` is an `if` in the else branch.
        let chain = arms.len() as u32;
        self.check_depth(depth + chain, span)?;
        let mut else_branch = else_block.map(|b| Box::new(ElseBranch::Block(b)));
        let mut result = None;
        while let Some((start, cond, then_block)) = arms.pop() {
            let espan = Span {
                source: span.source,
                start,
                end: span.end,
            };
            let e = expr(
                ExprKind::If {
                    cond: Box::new(cond),
                    then_block,
                    else_branch: else_branch.take(),
                },
                espan,
            );
            if arms.is_empty() {
                result = Some(e);
            } else {
                else_branch = Some(Box::new(ElseBranch::If(e)));
            }
        }
        Ok((result.unwrap_or_else(|| hole(span)), depth + chain))
    }

    fn binary(&mut self, p: P) -> R<D> {
        let mut operands: Vec<D> = Vec::new();
        let mut ops: Vec<BinaryOp> = Vec::new();
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::unary => {
                    let e = self.unary(c)?;
                    operands.push(e);
                }
                Rule::binary_op => {
                    let op = binary_op(c.as_str());
                    // Left associative: reduce while the stacked operator binds at least as tightly.
                    while ops
                        .last()
                        .is_some_and(|top| top.precedence() >= op.precedence())
                    {
                        self.reduce(&mut operands, &mut ops)?;
                    }
                    ops.push(op);
                }
                _ => {}
            }
        }
        while !ops.is_empty() {
            self.reduce(&mut operands, &mut ops)?;
        }
        Ok(operands
            .pop()
            .unwrap_or_else(|| (hole(self.span_dummy()), 1)))
    }

    fn reduce(&mut self, operands: &mut Vec<D>, ops: &mut Vec<BinaryOp>) -> R<()> {
        let (Some(op), Some((rhs, dr)), Some((lhs, dl))) =
            (ops.pop(), operands.pop(), operands.pop())
        else {
            return Ok(());
        };
        let span = lhs.span.to(rhs.span);
        let depth = dl.max(dr) + 1;
        self.check_depth(depth, span)?;
        operands.push((
            expr(
                ExprKind::Binary {
                    op,
                    lhs: Box::new(lhs),
                    rhs: Box::new(rhs),
                },
                span,
            ),
            depth,
        ));
        Ok(())
    }

    fn unary(&mut self, p: P) -> R<D> {
        let mut prefixes = Vec::new();
        let mut operand = None;
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::prefix_op => {
                    let op = if c.as_str() == "!" {
                        UnaryOp::Not
                    } else {
                        UnaryOp::Neg
                    };
                    prefixes.push((op, self.span(&c).start));
                }
                Rule::postfix => operand = Some(self.postfix(c)?),
                _ => {}
            }
        }
        let (mut e, mut d) = operand.unwrap_or_else(|| (hole(self.span_dummy()), 1));
        while let Some((op, start)) = prefixes.pop() {
            let span = Span {
                source: e.span.source,
                start,
                end: e.span.end,
            };
            d += 1;
            self.check_depth(d, span)?;
            e = expr(
                ExprKind::Unary {
                    op,
                    expr: Box::new(e),
                },
                span,
            );
        }
        Ok((e, d))
    }

    fn postfix(&mut self, p: P) -> R<D> {
        let mut acc: Option<D> = None;
        for c in p.into_inner() {
            let cspan = self.span(&c);
            let next = match (c.as_rule(), acc.take()) {
                (Rule::member, Some((base, d))) => {
                    let mut name = missing(cspan);
                    let mut args = None;
                    for i in c.into_inner() {
                        match i.as_rule() {
                            Rule::ident => name = self.ident(i),
                            Rule::call_args => args = Some(self.call_args(i)?),
                            _ => {}
                        }
                    }
                    let span = base.span.to(cspan);
                    match args {
                        Some((args, da)) => (
                            expr(
                                ExprKind::Method {
                                    receiver: Box::new(base),
                                    name,
                                    args,
                                },
                                span,
                            ),
                            d.max(da) + 1,
                        ),
                        None => (
                            expr(
                                ExprKind::Field {
                                    expr: Box::new(base),
                                    name,
                                },
                                span,
                            ),
                            d + 1,
                        ),
                    }
                }
                (Rule::index, Some((base, d))) => {
                    let (index, di) = self.index(c)?;
                    let span = base.span.to(cspan);
                    (
                        expr(
                            ExprKind::Index {
                                expr: Box::new(base),
                                index: Box::new(index),
                            },
                            span,
                        ),
                        d.max(di) + 1,
                    )
                }
                (_, None) => self.primary(c)?,
                (_, Some(prev)) => prev,
            };
            self.check_depth(next.1, next.0.span)?;
            acc = Some(next);
        }
        Ok(acc.unwrap_or_else(|| (hole(self.span_dummy()), 1)))
    }

    fn primary(&mut self, p: P) -> R<D> {
        let span = self.span(&p);
        Ok(match p.as_rule() {
            Rule::number => {
                let n = self.num(p);
                (expr(ExprKind::Num(n), span), 1)
            }
            Rule::bool_lit => (expr(ExprKind::Bool(p.as_str() == "true"), span), 1),
            Rule::string => {
                let body = p.into_inner().next().map_or("", |b| b.as_str());
                (expr(ExprKind::Str(unescape(body)), span), 1)
            }
            Rule::name => {
                let id = self.ident(p);
                (expr(ExprKind::Name(id), span), 1)
            }
            Rule::paren => {
                let inner = p.into_inner().find(|i| i.as_rule() == Rule::expr);
                let (e, d) = match inner {
                    Some(i) => self.expr(i)?,
                    None => (hole(span), 1),
                };
                (expr(ExprKind::Paren(Box::new(e)), span), d + 1)
            }
            Rule::vector => {
                let mut items = Vec::new();
                let mut count = None;
                let mut depth = 0;
                for i in p.into_inner() {
                    match i.as_rule() {
                        Rule::expr => {
                            let (e, d) = self.expr(i)?;
                            depth = depth.max(d);
                            items.push(e);
                        }
                        Rule::fill_count => {
                            if let Some(c) = i.into_inner().find(|c| c.as_rule() == Rule::expr) {
                                let (e, d) = self.expr(c)?;
                                depth = depth.max(d);
                                count = Some(e);
                            }
                        }
                        _ => {}
                    }
                }
                let kind = match (count, items.pop()) {
                    (Some(count), Some(value)) => ExprKind::Fill {
                        value: Box::new(value),
                        count: Box::new(count),
                    },
                    (_, last) => {
                        items.extend(last);
                        ExprKind::Vector(items)
                    }
                };
                (expr(kind, span), depth + 1)
            }
            Rule::call => {
                let mut callee = missing(span);
                let mut args = (Vec::new(), 0);
                for i in p.into_inner() {
                    match i.as_rule() {
                        Rule::ident | Rule::cast_name => callee = self.ident(i),
                        Rule::call_args => args = self.call_args(i)?,
                        _ => {}
                    }
                }
                (
                    expr(
                        ExprKind::Call {
                            callee,
                            args: args.0,
                        },
                        span,
                    ),
                    args.1 + 1,
                )
            }
            _ => (hole(span), 1),
        })
    }

    fn call_args(&mut self, p: P) -> R<(Vec<Arg>, u32)> {
        let mut args = Vec::new();
        let mut depth = 0;
        for a in p.into_inner().filter(|i| i.as_rule() == Rule::arg) {
            let span = self.span(&a);
            let mut name = None;
            let mut value = None;
            for i in a.into_inner() {
                match i.as_rule() {
                    Rule::ident => name = Some(self.ident(i)),
                    Rule::expr => {
                        let (e, d) = self.expr(i)?;
                        depth = depth.max(d);
                        value = Some(e);
                    }
                    _ => {}
                }
            }
            args.push(Arg {
                name,
                value: value.unwrap_or_else(|| hole(span)),
                span,
            });
        }
        Ok((args, depth))
    }
}

/// A name, or fields and elements of one: what `=` can assign to.
fn is_place(e: &Expr) -> bool {
    let mut e = e;
    loop {
        match &e.kind {
            ExprKind::Name(_) => return true,
            ExprKind::Field { expr, .. } | ExprKind::Index { expr, .. } => e = expr,
            _ => return false,
        }
    }
}

fn binary_op(text: &str) -> BinaryOp {
    match text {
        "??" => BinaryOp::Coalesce,
        "||" => BinaryOp::Or,
        "&&" => BinaryOp::And,
        "==" => BinaryOp::Eq,
        "!=" => BinaryOp::Ne,
        "<" => BinaryOp::Lt,
        "<=" => BinaryOp::Le,
        ">" => BinaryOp::Gt,
        ">=" => BinaryOp::Ge,
        "+" => BinaryOp::Add,
        "-" => BinaryOp::Sub,
        "*" => BinaryOp::Mul,
        "/" => BinaryOp::Div,
        _ => BinaryOp::Rem,
    }
}

/// The value of a string body: `\"` and `\\` are the only escapes.
fn unescape(body: &str) -> String {
    let mut out = String::with_capacity(body.len());
    let mut chars = body.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            if let Some(n) = chars.next() {
                out.push(n);
            }
        } else {
            out.push(c);
        }
    }
    out
}

// The grammar guarantees every part is present; these stand-ins keep lowering
// total without `unwrap` should the grammar and this file ever disagree.
fn missing(span: Span) -> Ident {
    Ident {
        name: String::new(),
        span,
    }
}

fn hole(span: Span) -> Expr {
    expr(ExprKind::Bool(false), span)
}

fn empty_block(span: Span) -> Block {
    Block {
        stmts: Vec::new(),
        tail: None,
        span,
    }
}

// ---------------------------------------------------------------- ExprIds

/// Numbers every expression of `file` in pre-order, from 0.
pub(crate) fn number_exprs(file: &mut File) {
    let mut next = 0u32;
    for item in &mut file.items {
        match item {
            Item::Project(_) | Item::Use(_) | Item::Type(_) | Item::Enum(_) | Item::Slot(_) => {}
            Item::Property(p) => number_formula(&mut p.formula, &mut next),
            Item::Const(c) => number(&mut c.value, &mut next),
            Item::Fn(f) => number_block(&mut f.body, &mut next),
            Item::World(w) => {
                for m in &mut w.members {
                    match m {
                        WorldMember::Field { init, .. } => number(init, &mut next),
                        WorldMember::Reject { cond, .. } => number(cond, &mut next),
                    }
                }
            }
            Item::Skill(s) => {
                if let Some(b) = &mut s.body {
                    number_block(b, &mut next);
                }
            }
            Item::Model(m) => number(&mut m.value, &mut next),
            Item::Reward(r) => number(&mut r.value, &mut next),
            Item::Evolve(e) => {
                for s in &mut e.settings {
                    for v in &mut s.values {
                        number(v, &mut next);
                    }
                }
            }
            Item::Fsa(f) => {
                for s in &mut f.states {
                    for a in &mut s.args {
                        number(&mut a.value, &mut next);
                    }
                }
            }
        }
    }
}

/// The expressions of a formula's `world(...)` atoms (depth bounded by the parser).
fn number_formula(f: &mut Formula, next: &mut u32) {
    match &mut f.kind {
        FormulaKind::World(e) => number(e, next),
        FormulaKind::Unary { operand, .. } => number_formula(operand, next),
        FormulaKind::Binary { lhs, rhs, .. } => {
            number_formula(lhs, next);
            number_formula(rhs, next);
        }
        FormulaKind::Paren(inner) => number_formula(inner, next),
        _ => {}
    }
}

fn number_block(b: &mut Block, next: &mut u32) {
    for s in &mut b.stmts {
        match s {
            Stmt::Let {
                value, else_block, ..
            } => {
                number(value, next);
                if let Some(b) = else_block {
                    number_block(b, next);
                }
            }
            Stmt::Assign { target, value, .. } => {
                number(target, next);
                number(value, next);
            }
            Stmt::Return { value, .. } => number(value, next),
            Stmt::Expr { expr, .. } => number(expr, next),
            Stmt::For { iter, hi, body, .. } => {
                number(iter, next);
                if let Some(h) = hi {
                    number(h, next);
                }
                number_block(body, next);
            }
            Stmt::Break(_) | Stmt::Continue(_) => {}
        }
    }
    if let Some(t) = &mut b.tail {
        number(t, next);
    }
}

fn number(e: &mut Expr, next: &mut u32) {
    e.id = ExprId(*next);
    *next += 1;
    match &mut e.kind {
        ExprKind::Num(_) | ExprKind::Bool(_) | ExprKind::Str(_) | ExprKind::Name(_) => {}
        ExprKind::Vector(items) => items.iter_mut().for_each(|i| number(i, next)),
        ExprKind::Fill { value, count } => {
            number(value, next);
            number(count, next);
        }
        ExprKind::Paren(inner) => number(inner, next),
        ExprKind::Unary { expr, .. } => number(expr, next),
        ExprKind::Binary { lhs, rhs, .. } => {
            number(lhs, next);
            number(rhs, next);
        }
        ExprKind::Call { args, .. } => args.iter_mut().for_each(|a| number(&mut a.value, next)),
        ExprKind::Method { receiver, args, .. } => {
            number(receiver, next);
            args.iter_mut().for_each(|a| number(&mut a.value, next));
        }
        ExprKind::Field { expr, .. } => number(expr, next),
        ExprKind::Index { expr, index } => {
            number(expr, next);
            number(index, next);
        }
        ExprKind::If {
            cond,
            then_block,
            else_branch,
        } => {
            number(cond, next);
            number_block(then_block, next);
            match else_branch.as_deref_mut() {
                Some(ElseBranch::Block(b)) => number_block(b, next),
                Some(ElseBranch::If(e)) => number(e, next),
                None => {}
            }
        }
    }
}

//! Formatter tests: `tests/data/fmt/*.fsa` fixtures (`## Input` / `## Output`
//! snapshots), and the formatter's guarantees on every fixture, every parse
//! fixture, and every `.fsa` file under `examples/` and `stdlib/`: formatting
//! is idempotent, keeps the tree and the comments, and `examples/` and
//! `stdlib/` are already formatted.

use fsac::source::SourceId;
use fsac::syntax::{self, Parsed};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every `.fsa` file below `dir` (none if it does not exist), sorted.
pub fn fsa_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else if p.extension().is_some_and(|x| x == "fsa") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn parse_clean(path: &Path, text: &str) -> Parsed {
    let parsed = syntax::parse(SourceId(0), text);
    assert!(
        parsed.diagnostics.is_empty(),
        "{}: {:?}",
        path.display(),
        parsed.diagnostics
    );
    parsed
}

fn comment_texts(parsed: &Parsed) -> Vec<String> {
    parsed
        .trivia
        .comments
        .iter()
        .map(|c| c.text.clone())
        .collect()
}

/// The guarantees of `docs/language.md` ("Formatting") for one source; returns the formatted text.
pub fn check_guarantees(path: &Path, text: &str) -> String {
    let before = parse_clean(path, text);
    let once = syntax::format(&before.file, &before.trivia, text);
    let after = parse_clean(path, &once);
    assert_eq!(
        syntax::dump(&after.file),
        syntax::dump(&before.file),
        "{}: formatting changed the tree",
        path.display()
    );
    assert_eq!(
        comment_texts(&after),
        comment_texts(&before),
        "{}: formatting changed the comments",
        path.display()
    );
    let twice = syntax::format(&after.file, &after.trivia, &once);
    assert_eq!(
        twice,
        once,
        "{}: formatting is not idempotent",
        path.display()
    );
    once
}

#[test]
fn fixtures() {
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path("../data/fmt/snapshots");
    settings.set_prepend_module_to_snapshot(false);
    settings.set_omit_expression(true);
    settings.bind(|| {
        insta::glob!("../data", "fmt/*.fsa", |path| {
            let text = std::fs::read_to_string(path).unwrap();
            let out = check_guarantees(path, &text);
            insta::assert_snapshot!(format!("## Input\n{text}\n## Output\n{out}"));
        });
    });
}

#[test]
fn guarantees_on_parse_fixtures() {
    for path in fsa_files(&root().join("tests/data/parse/ok")) {
        let text = std::fs::read_to_string(&path).unwrap();
        check_guarantees(&path, &text);
    }
}

#[test]
fn guarantees_on_examples_and_stdlib() {
    for dir in ["examples", "stdlib"] {
        for path in fsa_files(&root().join(dir)) {
            let text = std::fs::read_to_string(&path).unwrap();
            check_guarantees(&path, &text);
        }
    }
}

#[test]
fn examples_and_stdlib_are_formatted() {
    let mut unformatted = Vec::new();
    for dir in ["examples", "stdlib"] {
        for path in fsa_files(&root().join(dir)) {
            let text = std::fs::read_to_string(&path).unwrap();
            if check_guarantees(&path, &text) != text {
                unformatted.push(path.display().to_string());
            }
        }
    }
    assert!(
        unformatted.is_empty(),
        "not formatted (run `fsac fmt`): {unformatted:?}"
    );
}

#[test]
fn print_without_comments() {
    let text = "// c\nfsa F -> done { start A\n state A = S(p: [0.5]) { ok -> exit done } }";
    let parsed = syntax::parse(SourceId(0), text);
    assert!(parsed.diagnostics.is_empty());
    insta::assert_snapshot!(syntax::print(&parsed.file), @r"
    fsa F -> done {
        start A
        state A = S(p: [0.5]) {
            ok -> exit done
        }
    }
    ");
}

#[test]
fn format_source_reports_errors() {
    assert!(syntax::format_source(SourceId(0), "const = 1").is_err());
    assert_eq!(
        syntax::format_source(SourceId(0), "const  X=1").unwrap(),
        "const X = 1\n"
    );
    assert_eq!(syntax::format_source(SourceId(0), "").unwrap(), "");
}

/// `FSA_FMT=path cargo test --test it fmt::scratch -- --ignored` writes the formatted file to `path.out`.
#[test]
#[ignore]
fn scratch() {
    let Ok(path) = std::env::var("FSA_FMT") else {
        return;
    };
    let text = std::fs::read_to_string(&path).unwrap();
    match syntax::format_source(SourceId(0), &text) {
        Ok(out) => std::fs::write(format!("{path}.out"), out).unwrap(),
        Err(d) => println!("{d:?}"),
    }
}

/// Random syntax trees: printing then parsing gives the same tree (ignoring spans and ids).
mod roundtrip {
    use fsac::source::{SourceId, Span};
    use fsac::syntax::{self, ast::*};
    use proptest::collection::vec;
    use proptest::option;
    use proptest::prelude::*;

    const D: Span = Span::DETACHED;

    fn e(kind: ExprKind) -> Expr {
        Expr {
            id: ExprId(0),
            kind,
            span: D,
        }
    }

    fn id(name: String) -> Ident {
        Ident { name, span: D }
    }

    const KEYWORDS: &[&str] = &[
        "use", "const", "type", "fn", "world", "slot", "skill", "model", "reward", "evolve", "fsa",
        "let", "else", "if", "return", "reject", "reads", "writes", "exit", "start", "state",
        "limit", "in", "true", "false", "real", "int", "bool", "for", "break", "continue",
    ];

    fn name() -> impl Strategy<Value = String> {
        "[a-zA-Z_][a-zA-Z0-9_]{0,5}".prop_filter("keyword", |s| !KEYWORDS.contains(&s.as_str()))
    }

    fn ident() -> impl Strategy<Value = Ident> {
        name().prop_map(id)
    }

    /// Any identifier-shaped word, keywords included (module paths, setting keys).
    fn word() -> impl Strategy<Value = Ident> {
        prop_oneof![
            ident(),
            proptest::sample::select(KEYWORDS).prop_map(|k| id(k.to_string()))
        ]
    }

    /// A module path segment: a word, keywords included, or one with `-`s.
    fn module_word() -> impl Strategy<Value = Ident> {
        prop_oneof![
            word(),
            "[a-z][a-z0-9]{0,3}(-[a-z0-9]{1,3}){1,2}".prop_map(id)
        ]
    }

    fn num_text() -> impl Strategy<Value = String> {
        "[0-9]{1,3}(\\.[0-9]{1,3})?([eE][+-]?[0-9])?"
    }

    fn signed_text() -> impl Strategy<Value = String> {
        (any::<bool>(), num_text()).prop_map(|(neg, t)| if neg { format!("-{t}") } else { t })
    }

    fn num() -> impl Strategy<Value = Num> {
        num_text().prop_map(|text| Num { text, span: D })
    }

    fn signed() -> impl Strategy<Value = Num> {
        signed_text().prop_map(|text| Num { text, span: D })
    }

    fn int() -> impl Strategy<Value = Num> {
        "[0-9]{1,3}".prop_map(|text| Num { text, span: D })
    }

    fn unary_op() -> impl Strategy<Value = UnaryOp> {
        prop_oneof![Just(UnaryOp::Neg), Just(UnaryOp::Not)]
    }

    fn binary_op() -> impl Strategy<Value = BinaryOp> {
        use BinaryOp::*;
        proptest::sample::select(vec![
            Coalesce, Or, And, Eq, Ne, Lt, Le, Gt, Ge, Add, Sub, Mul, Div, Rem,
        ])
    }

    fn arg(inner: BoxedStrategy<Expr>) -> impl Strategy<Value = Arg> {
        (option::of(ident()), inner).prop_map(|(name, value)| Arg {
            name,
            value,
            span: D,
        })
    }

    fn block(inner: BoxedStrategy<Expr>) -> impl Strategy<Value = Block> {
        (vec(stmt(inner.clone()), 0..3), option::of(inner)).prop_map(|(stmts, tail)| Block {
            stmts,
            tail: tail.map(Box::new),
            span: D,
        })
    }

    fn place(inner: BoxedStrategy<Expr>) -> impl Strategy<Value = Expr> {
        let step = prop_oneof![ident().prop_map(Ok), inner.prop_map(Err)];
        (ident(), vec(step, 0..3)).prop_map(|(base, steps)| {
            let mut p = e(ExprKind::Name(base));
            for s in steps {
                p = match s {
                    Ok(name) => e(ExprKind::Field {
                        expr: Box::new(p),
                        name,
                    }),
                    Err(index) => e(ExprKind::Index {
                        expr: Box::new(p),
                        index: Box::new(index),
                    }),
                };
            }
            p
        })
    }

    fn stmt(inner: BoxedStrategy<Expr>) -> impl Strategy<Value = Stmt> {
        let ret = inner
            .clone()
            .prop_map(|value| Stmt::Return { value, span: D });
        let else_block = vec(ret.clone(), 0..2).prop_map(|stmts| Block {
            stmts,
            tail: None,
            span: D,
        });
        let body = vec(
            prop_oneof![
                Just(Stmt::Break(D)),
                Just(Stmt::Continue(D)),
                inner.clone().prop_map(|expr| Stmt::Expr { expr, span: D }),
            ],
            0..3,
        )
        .prop_map(|stmts| Block {
            stmts,
            tail: None,
            span: D,
        });
        prop_oneof![
            (ident(), inner.clone(), option::of(inner.clone()), body).prop_map(
                |(var, iter, hi, body)| Stmt::For {
                    var,
                    iter,
                    hi,
                    body,
                    span: D
                }
            ),
            (ident(), inner.clone(), option::of(else_block)).prop_map(
                |(name, value, else_block)| Stmt::Let {
                    name,
                    value,
                    else_block,
                    span: D
                }
            ),
            (place(inner.clone()), inner.clone()).prop_map(|(target, value)| Stmt::Assign {
                target,
                value,
                span: D
            }),
            ret,
            inner.prop_map(|expr| Stmt::Expr { expr, span: D }),
        ]
    }

    fn expr() -> BoxedStrategy<Expr> {
        let leaf = prop_oneof![
            num().prop_map(|n| e(ExprKind::Num(n))),
            any::<bool>().prop_map(|b| e(ExprKind::Bool(b))),
            "[ -~é→]{0,6}".prop_map(|s| e(ExprKind::Str(s))),
            ident().prop_map(|i| e(ExprKind::Name(i))),
            Just(e(ExprKind::Name(id("exit".into())))),
        ];
        leaf.prop_recursive(4, 40, 4, |inner| {
            let if_expr = (
                inner.clone(),
                block(inner.clone()),
                option::of(block(inner.clone())),
            )
                .prop_map(|(cond, then_block, else_block)| {
                    e(ExprKind::If {
                        cond: Box::new(cond),
                        then_block,
                        else_branch: else_block.map(|b| Box::new(ElseBranch::Block(b))),
                    })
                })
                .boxed();
            prop_oneof![
                vec(inner.clone(), 0..4).prop_map(|v| e(ExprKind::Vector(v))),
                (inner.clone(), inner.clone()).prop_map(|(v, c)| e(ExprKind::Fill {
                    value: Box::new(v),
                    count: Box::new(c)
                })),
                (
                    proptest::sample::select(vec!["int", "real"]),
                    vec(arg(inner.clone()), 0..2)
                )
                    .prop_map(|(c, args)| e(ExprKind::Call {
                        callee: id(c.to_string()),
                        args
                    })),
                inner.clone().prop_map(|x| e(ExprKind::Paren(Box::new(x)))),
                (unary_op(), inner.clone()).prop_map(|(op, x)| e(ExprKind::Unary {
                    op,
                    expr: Box::new(x)
                })),
                (binary_op(), inner.clone(), inner.clone()).prop_map(|(op, l, r)| e(
                    ExprKind::Binary {
                        op,
                        lhs: Box::new(l),
                        rhs: Box::new(r)
                    }
                )),
                (ident(), vec(arg(inner.clone()), 0..3))
                    .prop_map(|(callee, args)| e(ExprKind::Call { callee, args })),
                (inner.clone(), ident(), vec(arg(inner.clone()), 0..3)).prop_map(
                    |(r, name, args)| e(ExprKind::Method {
                        receiver: Box::new(r),
                        name,
                        args
                    })
                ),
                (inner.clone(), ident()).prop_map(|(x, name)| e(ExprKind::Field {
                    expr: Box::new(x),
                    name
                })),
                (inner.clone(), inner.clone()).prop_map(|(x, i)| e(ExprKind::Index {
                    expr: Box::new(x),
                    index: Box::new(i)
                })),
                if_expr.clone(),
                (inner.clone(), block(inner.clone()), if_expr).prop_map(
                    |(cond, then_block, next)| e(ExprKind::If {
                        cond: Box::new(cond),
                        then_block,
                        else_branch: Some(Box::new(ElseBranch::If(next))),
                    })
                ),
            ]
        })
        .boxed()
    }

    fn type_expr() -> impl Strategy<Value = TypeExpr> {
        let base = prop_oneof![
            Just(TypeExpr::Real(D)),
            Just(TypeExpr::Int(D)),
            Just(TypeExpr::Bool(D)),
            ident().prop_map(TypeExpr::Named),
        ];
        let dim = prop_oneof![
            int().prop_map(ArrayLen::Num),
            ident().prop_map(ArrayLen::Const)
        ];
        prop_oneof![
            base.clone(),
            int().prop_map(|len| TypeExpr::Vector { len, span: D }),
            (base, vec(dim, 1..3)).prop_map(|(elem, mut dims)| {
                // `real[3]` parses as the vector type.
                if matches!(elem, TypeExpr::Real(_))
                    && dims.len() == 1
                    && matches!(dims[0], ArrayLen::Num(_))
                {
                    if let Some(ArrayLen::Num(len)) = dims.pop() {
                        return TypeExpr::Vector { len, span: D };
                    }
                }
                TypeExpr::Array {
                    elem: Box::new(elem),
                    dims,
                    span: D,
                }
            }),
        ]
    }

    fn field() -> impl Strategy<Value = FieldDecl> {
        (ident(), type_expr()).prop_map(|(name, ty)| FieldDecl { name, ty, span: D })
    }

    fn range() -> impl Strategy<Value = RangeLit> {
        (signed(), signed()).prop_map(|(lo, hi)| RangeLit { lo, hi, span: D })
    }

    fn param() -> impl Strategy<Value = SkillParam> {
        let kind_arg = (
            ident(),
            prop_oneof![
                signed().prop_map(KindValue::Num),
                range().prop_map(KindValue::Range)
            ],
        )
            .prop_map(|(name, value)| KindArg {
                name,
                value,
                span: D,
            });
        let ty = prop_oneof![
            range().prop_map(|range| ParamTy::Real { range, span: D }),
            (int(), range()).prop_map(|(len, range)| ParamTy::Vector {
                len,
                range,
                span: D
            }),
            (ident(), vec(kind_arg, 0..4)).prop_map(|(kind, args)| ParamTy::Kind {
                kind,
                args,
                span: D
            }),
            range().prop_map(|range| ParamTy::Int { range, span: D }),
            Just(ParamTy::Bool { span: D }),
            ident().prop_map(|name| ParamTy::Named { name, span: D }),
        ];
        (ident(), ty).prop_map(|(name, ty)| SkillParam { name, ty, span: D })
    }

    fn state() -> impl Strategy<Value = StateDecl> {
        let gene = signed().prop_map(|n| e(ExprKind::Num(n))).boxed();
        // State values: a number, a list, `true`/`false`, a variant (`left`, `Side.left`).
        let value = prop_oneof![
            gene.clone(),
            vec(gene, 0..12).prop_map(|v| e(ExprKind::Vector(v))),
            any::<bool>().prop_map(|b| e(ExprKind::Bool(b))),
            ident().prop_map(|v| e(ExprKind::Name(v))),
            (ident(), ident()).prop_map(|(t, v)| e(ExprKind::Field {
                expr: Box::new(e(ExprKind::Name(t))),
                name: v
            })),
        ];
        let arg = (option::of(ident()), value).prop_map(|(name, value)| Arg {
            name,
            value,
            span: D,
        });
        let target = prop_oneof![
            ident().prop_map(Target::State),
            ident().prop_map(Target::Exit)
        ];
        let transition = (ident(), target).prop_map(|(outcome, target)| Transition {
            outcome,
            target,
            span: D,
        });
        (ident(), ident(), vec(arg, 0..3), vec(transition, 0..3)).prop_map(
            |(name, skill, args, transitions)| StateDecl {
                name,
                skill,
                args,
                transitions,
                span: D,
            },
        )
    }

    fn item() -> impl Strategy<Value = Item> {
        let x = expr();
        prop_oneof![
            "[a-z./ -]{0,12}".prop_map(|path| Item::Project(ProjectItem {
                path,
                path_span: D,
                span: D,
            })),
            (vec(module_word(), 1..3), vec(ident(), 1..3), any::<bool>()).prop_map(
                |(path, mut names, braced)| {
                    if !braced {
                        names.truncate(1);
                    }
                    Item::Use(UseItem {
                        path,
                        names,
                        braced,
                        span: D,
                    })
                }
            ),
            (ident(), option::of(type_expr()), x.clone()).prop_map(
                |(name, ty, value)| Item::Const(ConstItem {
                    name,
                    ty,
                    value,
                    span: D
                })
            ),
            (ident(), vec(field(), 0..4)).prop_map(|(name, fields)| Item::Type(TypeItem {
                name,
                fields,
                span: D
            })),
            (ident(), vec(ident(), 0..4)).prop_map(|(name, variants)| Item::Enum(EnumItem {
                name,
                variants,
                span: D
            })),
            (ident(), vec(field(), 0..3), type_expr(), block(x.clone())).prop_map(
                |(name, params, ret, body)| {
                    Item::Fn(FnItem {
                        name,
                        params,
                        ret,
                        body,
                        span: D,
                    })
                }
            ),
            (
                ident(),
                vec((ident(), type_expr(), x.clone(), any::<bool>()), 0..4)
            )
                .prop_map(|(name, ms)| {
                    let members = ms
                        .into_iter()
                        .map(|(name, ty, init, reject)| {
                            if reject {
                                WorldMember::Reject {
                                    cond: init,
                                    span: D,
                                }
                            } else {
                                WorldMember::Field {
                                    name,
                                    ty,
                                    init,
                                    span: D,
                                }
                            }
                        })
                        .collect();
                    Item::World(WorldItem {
                        name,
                        members,
                        span: D,
                    })
                }),
            (ident(), type_expr()).prop_map(|(name, ty)| Item::Slot(SlotItem {
                name,
                ty,
                span: D
            })),
            (
                ident(),
                vec(param(), 0..3),
                vec(ident(), 0..2),
                vec(ident(), 0..2),
                vec((ident(), any::<bool>()), 1..3),
                option::of(block(x.clone())),
                any::<bool>()
            )
                .prop_map(|(name, params, reads, writes, outcomes, body, robot)| {
                    let outcomes = outcomes
                        .into_iter()
                        .map(|(name, exit)| OutcomeDecl {
                            name,
                            exit,
                            span: D,
                        })
                        .collect();
                    Item::Skill(SkillItem {
                        robot,
                        name,
                        params,
                        reads,
                        writes,
                        outcomes,
                        body,
                        span: D,
                    })
                }),
            (ident(), x.clone()).prop_map(|(name, value)| Item::Model(ModelItem {
                name,
                value,
                span: D
            })),
            (ident(), x.clone()).prop_map(|(name, value)| Item::Reward(RewardItem {
                kind: RewardKind::Reward,
                name,
                value,
                span: D
            })),
            (ident(), vec((word(), vec(x.clone(), 1..3)), 0..3)).prop_map(|(name, settings)| {
                let settings = settings
                    .into_iter()
                    .map(|(key, values)| Setting {
                        key,
                        values,
                        span: D,
                    })
                    .collect();
                Item::Evolve(EvolveItem {
                    name,
                    settings,
                    span: D,
                })
            }),
            (
                ident(),
                vec(ident(), 1..3),
                ident(),
                option::of(int()),
                option::of(ident()),
                vec(state(), 0..3)
            )
                .prop_map(|(name, outcomes, start, limit, reward, states)| Item::Fsa(
                    FsaItem {
                        name,
                        outcomes,
                        start,
                        limit,
                        reward,
                        success: Vec::new(),
                        satisfies: Vec::new(),
                        states,
                        span: D
                    }
                )),
        ]
    }

    // ---- making a random tree one the parser can produce

    /// Binding level: `if` 0, binary operators their precedence, unary 8, postfix and atoms 9.
    fn level(x: &Expr) -> u8 {
        match &x.kind {
            ExprKind::If { .. } => 0,
            ExprKind::Binary { op, .. } => op.precedence(),
            ExprKind::Unary { .. } => 8,
            _ => 9,
        }
    }

    fn paren(x: Expr) -> Expr {
        e(ExprKind::Paren(Box::new(x)))
    }

    /// Adds the parentheses a tree needs to print as itself, given the level its place requires.
    fn fix(mut x: Expr, min: u8) -> Expr {
        x.kind = match x.kind {
            ExprKind::Vector(v) => ExprKind::Vector(v.into_iter().map(|i| fix(i, 0)).collect()),
            ExprKind::Fill { value, count } => ExprKind::Fill {
                value: Box::new(fix(*value, 0)),
                count: Box::new(fix(*count, 0)),
            },
            ExprKind::Paren(i) => ExprKind::Paren(Box::new(fix(*i, 0))),
            ExprKind::Unary { op, expr } => ExprKind::Unary {
                op,
                expr: Box::new(fix(*expr, 8)),
            },
            ExprKind::Binary { op, lhs, rhs } => {
                let p = op.precedence();
                ExprKind::Binary {
                    op,
                    lhs: Box::new(fix(*lhs, p)),
                    rhs: Box::new(fix(*rhs, p + 1)),
                }
            }
            ExprKind::Call { callee, args } => ExprKind::Call {
                callee,
                args: fix_args(args),
            },
            ExprKind::Method {
                receiver,
                name,
                args,
            } => ExprKind::Method {
                receiver: Box::new(fix(*receiver, 9)),
                name,
                args: fix_args(args),
            },
            ExprKind::Field { expr, name } => ExprKind::Field {
                expr: Box::new(fix(*expr, 9)),
                name,
            },
            ExprKind::Index { expr, index } => ExprKind::Index {
                expr: Box::new(fix(*expr, 9)),
                index: Box::new(fix(*index, 0)),
            },
            ExprKind::If {
                cond,
                then_block,
                else_branch,
            } => ExprKind::If {
                cond: Box::new(fix(*cond, 1)),
                then_block: fix_block(then_block),
                else_branch: else_branch.map(|b| {
                    Box::new(match *b {
                        ElseBranch::Block(b) => ElseBranch::Block(fix_block(b)),
                        ElseBranch::If(i) => ElseBranch::If(fix(i, 0)),
                    })
                }),
            },
            k => k,
        };
        if level(&x) < min {
            paren(x)
        } else {
            x
        }
    }

    fn fix_args(args: Vec<Arg>) -> Vec<Arg> {
        args.into_iter()
            .map(|a| Arg {
                value: fix(a.value, 0),
                ..a
            })
            .collect()
    }

    /// True if an `if` chain ends without a final `else` (a following `else` would join it).
    fn open_if(x: &Expr) -> bool {
        match &x.kind {
            ExprKind::If {
                else_branch: None, ..
            } => true,
            ExprKind::If {
                else_branch: Some(b),
                ..
            } => matches!(&**b, ElseBranch::If(i) if open_if(i)),
            _ => false,
        }
    }

    fn fix_block(mut b: Block) -> Block {
        b.stmts = b.stmts.into_iter().map(fix_stmt).collect();
        b.tail = b.tail.map(|t| Box::new(fix(*t, 0)));
        // The parser makes a final expression statement the tail.
        if b.tail.is_none() && matches!(b.stmts.last(), Some(Stmt::Expr { .. })) {
            if let Some(Stmt::Expr { expr, .. }) = b.stmts.pop() {
                b.tail = Some(Box::new(expr));
            }
        }
        b
    }

    fn fix_stmt(s: Stmt) -> Stmt {
        match s {
            Stmt::Let {
                name,
                value,
                else_block,
                span,
            } => {
                let mut value = fix(value, 0);
                if else_block.is_some() && open_if(&value) {
                    value = paren(value);
                }
                Stmt::Let {
                    name,
                    value,
                    else_block: else_block.map(fix_block),
                    span,
                }
            }
            Stmt::Assign {
                target,
                value,
                span,
            } => Stmt::Assign {
                target: fix_place(target),
                value: fix(value, 0),
                span,
            },
            Stmt::Return { value, span } => Stmt::Return {
                value: fix(value, 0),
                span,
            },
            Stmt::Expr { expr, span } => Stmt::Expr {
                expr: fix(expr, 0),
                span,
            },
            // The range's ends are binary operands: an `if` needs parentheses.
            Stmt::For {
                var,
                iter,
                hi,
                body,
                span,
            } => Stmt::For {
                var,
                iter: fix(iter, 1),
                hi: hi.map(|h| fix(h, 1)),
                body: fix_block(body),
                span,
            },
            s @ (Stmt::Break(_) | Stmt::Continue(_)) => s,
        }
    }

    fn fix_place(mut x: Expr) -> Expr {
        x.kind = match x.kind {
            ExprKind::Field { expr, name } => ExprKind::Field {
                expr: Box::new(fix_place(*expr)),
                name,
            },
            ExprKind::Index { expr, index } => ExprKind::Index {
                expr: Box::new(fix_place(*expr)),
                index: Box::new(fix(*index, 0)),
            },
            k => k,
        };
        x
    }

    fn fix_item(item: Item) -> Item {
        match item {
            Item::Const(mut c) => {
                c.value = fix(c.value, 0);
                Item::Const(c)
            }
            Item::Fn(mut f) => {
                f.body = fix_block(f.body);
                Item::Fn(f)
            }
            Item::World(mut w) => {
                w.members = w
                    .members
                    .into_iter()
                    .map(|m| match m {
                        WorldMember::Field {
                            name,
                            ty,
                            init,
                            span,
                        } => WorldMember::Field {
                            name,
                            ty,
                            init: fix(init, 0),
                            span,
                        },
                        WorldMember::Reject { cond, span } => WorldMember::Reject {
                            cond: fix(cond, 0),
                            span,
                        },
                    })
                    .collect();
                Item::World(w)
            }
            Item::Skill(mut s) => {
                s.body = s.body.map(fix_block);
                Item::Skill(s)
            }
            Item::Model(mut m) => {
                m.value = fix(m.value, 0);
                Item::Model(m)
            }
            Item::Reward(mut r) => {
                r.value = fix(r.value, 0);
                Item::Reward(r)
            }
            Item::Evolve(mut ev) => {
                for s in &mut ev.settings {
                    s.values = std::mem::take(&mut s.values)
                        .into_iter()
                        .map(|v| fix(v, 0))
                        .collect();
                }
                Item::Evolve(ev)
            }
            other => other,
        }
    }

    fn file() -> impl Strategy<Value = File> {
        vec(item(), 0..5).prop_map(|items| File {
            items: items.into_iter().map(fix_item).collect(),
            span: D,
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

        #[test]
        fn print_then_parse_gives_the_same_tree(file in file()) {
            let printed = syntax::print(&file);
            let parsed = syntax::parse(SourceId(0), &printed);
            prop_assert!(parsed.diagnostics.is_empty(), "{:?}\n{printed}", parsed.diagnostics);
            prop_assert_eq!(syntax::dump(&parsed.file), syntax::dump(&file), "{}", printed);
            let again = syntax::format(&parsed.file, &parsed.trivia, &printed);
            prop_assert_eq!(again, printed);
        }
    }
}

/// `FSA_BENCH=file cargo test --release --test it fmt::speed -- --ignored --nocapture`
#[test]
#[ignore]
fn speed() {
    let Ok(path) = std::env::var("FSA_BENCH") else {
        return;
    };
    let text = std::fs::read_to_string(&path).unwrap();
    for _ in 0..3 {
        let t = std::time::Instant::now();
        let parsed = syntax::parse(SourceId(0), &text);
        let parse = t.elapsed();
        let t = std::time::Instant::now();
        let out = syntax::format(&parsed.file, &parsed.trivia, &text);
        let format = t.elapsed();
        let mb = text.len() as f64 / 1e6;
        eprintln!(
            "{} bytes: parse {parse:?} ({:.1} MB/s), format {format:?} ({:.1} MB/s), {} diagnostics, out {} bytes",
            text.len(),
            mb / parse.as_secs_f64(),
            mb / format.as_secs_f64(),
            parsed.diagnostics.len(),
            out.len()
        );
    }
}

/// Comments inserted at random places of the fixtures survive formatting, in order.
mod comments_anywhere {
    use fsac::source::SourceId;
    use fsac::syntax;
    use proptest::prelude::*;
    use std::path::Path;

    /// Byte offsets of whitespace outside strings and comments.
    fn gaps(text: &str) -> Vec<usize> {
        let mut out = Vec::new();
        let mut in_string = false;
        let mut in_comment = false;
        let mut prev = '\0';
        for (i, c) in text.char_indices() {
            match c {
                '\n' => {
                    in_comment = false;
                    in_string = false;
                    out.push(i);
                }
                '"' if !in_comment && prev != '\\' => in_string = !in_string,
                '/' if !in_string && prev == '/' => in_comment = true,
                ' ' if !in_string && !in_comment => out.push(i),
                _ => {}
            }
            prev = c;
        }
        out
    }

    fn inputs() -> Vec<String> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut out = Vec::new();
        for dir in [
            "tests/data/parse/ok",
            "tests/data/fmt",
            "examples",
            "stdlib",
        ] {
            for p in super::fsa_files(&root.join(dir)) {
                out.push(std::fs::read_to_string(p).unwrap());
            }
        }
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

        #[test]
        fn inserted_comments_are_kept(seed in any::<usize>(), picks in proptest::collection::vec(any::<usize>(), 1..6)) {
            let inputs = inputs();
            let text = &inputs[seed % inputs.len()];
            let gaps = gaps(text);
            prop_assume!(!gaps.is_empty());
            let mut at: Vec<usize> = picks.iter().map(|p| gaps[p % gaps.len()]).collect();
            at.sort();
            at.dedup();
            let mut mutated = String::new();
            let mut last = 0;
            for (k, &pos) in at.iter().enumerate() {
                mutated.push_str(&text[last..pos]);
                mutated.push_str(&format!(" // inserted {k}\n"));
                last = pos;
            }
            mutated.push_str(&text[last..]);
            // A line break can end a call or an index; keep only insertions that mean the same.
            let original = syntax::parse(SourceId(0), text);
            let parsed = syntax::parse(SourceId(0), &mutated);
            prop_assume!(parsed.diagnostics.is_empty());
            prop_assume!(syntax::dump(&parsed.file) == syntax::dump(&original.file));
            super::check_guarantees(Path::new("<mutated>"), &mutated);
        }
    }
}

/// The deepest text the parser accepts also formats, on an ordinary test thread's stack.
#[test]
fn deepest_accepted_nesting_formats() {
    let n = syntax::MAX_NESTING - 1;
    let cases = [
        format!("const X = {}1{}", "(".repeat(n), ")".repeat(n)),
        format!("const X = {}1{}", "[".repeat(n), "]".repeat(n)),
        format!("const X = {}1{}", "f(".repeat(n), ")".repeat(n)),
        format!(
            "fn f() -> real {{ {}1{} }}",
            "if a { ".repeat(n - 1),
            " }".repeat(n - 1)
        ),
        format!("const X = 1{}", " + 1".repeat(500)),
    ];
    for text in cases {
        check_guarantees(Path::new("<deep>"), &text);
    }
}

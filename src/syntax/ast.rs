//! The syntax tree of one `.fsa` source: items, statements, expressions, with spans.
//!
//! The tree is owned and knows nothing of pest, checking or evaluation. Every
//! expression has an `ExprId`, unique within its source and assigned in
//! pre-order by the parser, so later phases can keep side tables keyed by it.
//! Number literals keep their spelling; parentheses are kept as `Paren` nodes,
//! so printing a tree gives back what was written, in canonical layout.
//! Comments are not in the tree: they live in `Trivia` beside it.

use crate::source::Span;

/// A name as written, with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// A number literal; `text` is the spelling (with a leading `-` in ranges and gene lists).
#[derive(Clone, Debug, PartialEq)]
pub struct Num {
    pub text: String,
    pub span: Span,
}

/// One parsed source.
#[derive(Clone, Debug, PartialEq)]
pub struct File {
    pub items: Vec<Item>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    Project(ProjectItem),
    Use(UseItem),
    Const(ConstItem),
    Type(TypeItem),
    Enum(EnumItem),
    Fn(FnItem),
    World(WorldItem),
    Slot(SlotItem),
    Skill(SkillItem),
    Model(ModelItem),
    Reward(RewardItem),
    Evolve(EvolveItem),
    Fsa(FsaItem),
    Property(PropertyItem),
}

/// `property NAME = formula` (`warn property ...`: a refutation is a warning).
#[derive(Clone, Debug, PartialEq)]
pub struct PropertyItem {
    pub name: Ident,
    pub warn: bool,
    pub formula: Formula,
    pub span: Span,
}

/// A temporal formula over finite traces.
#[derive(Clone, Debug, PartialEq)]
pub struct Formula {
    pub kind: FormulaKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum FormulaKind {
    /// `true` / `false`.
    Const(bool),
    /// `timeout`: the trace ends at a transition limit.
    Timeout,
    /// `Skill` (it runs) or `Skill.outcome` (it returns that outcome).
    Atom {
        skill: Ident,
        outcome: Option<Ident>,
    },
    /// `state S` or `state Automaton.S`: `path` has one or two names.
    State(Vec<Ident>),
    /// `exit NAME`.
    Exit(Ident),
    /// `world(EXPR)`: a `bool` expression over the world after the step.
    World(Box<Expr>),
    /// `step OP N`; `op` is the spelling (`<=`).
    Step {
        op: String,
        n: Num,
    },
    Unary {
        op: LtlUnary,
        operand: Box<Formula>,
    },
    Binary {
        op: LtlBinary,
        lhs: Box<Formula>,
        rhs: Box<Formula>,
    },
    Paren(Box<Formula>),
}

#[derive(Clone, Debug, PartialEq)]
pub enum LtlUnary {
    Not,
    Always,
    Eventually,
    Never,
    Next,
    WeakNext,
    Within(Num),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LtlBinary {
    And,
    Or,
    Implies,
    Until,
    Before,
}

impl LtlBinary {
    pub fn as_str(self) -> &'static str {
        match self {
            LtlBinary::And => "and",
            LtlBinary::Or => "or",
            LtlBinary::Implies => "implies",
            LtlBinary::Until => "until",
            LtlBinary::Before => "before",
        }
    }
}

/// `project "../examples"`: the folder this file's modules resolve from
/// (after the folder beside it) and its reads stay inside, when it is the
/// file fsac was given. `path` is as written, relative to the file's folder.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectItem {
    pub path: String,
    /// The string literal, quotes included.
    pub path_span: Span,
    pub span: Span,
}

/// `use pr2.world.Room` or `use std.geometry.{Pose, sees}`.
/// `path` is the module (`pr2.world`: file `pr2/world.fsa` beside the importing
/// file; `std.geometry`: the embedded stdlib), `names` the imported items.
#[derive(Clone, Debug, PartialEq)]
pub struct UseItem {
    pub path: Vec<Ident>,
    pub names: Vec<Ident>,
    /// Written with braces (`{A}`); kept so printing does not change the form.
    pub braced: bool,
    pub span: Span,
}

/// `const PI: real = 3.141592653589793`
#[derive(Clone, Debug, PartialEq)]
pub struct ConstItem {
    pub name: Ident,
    pub ty: Option<TypeExpr>,
    pub value: Expr,
    pub span: Span,
}

/// `type Pose { x: real, y: real, theta: real }`
#[derive(Clone, Debug, PartialEq)]
pub struct TypeItem {
    pub name: Ident,
    pub fields: Vec<FieldDecl>,
    pub span: Span,
}

/// `enum Side { left, right, straight }`: a type whose values are its
/// variants, stored as the variant's index.
#[derive(Clone, Debug, PartialEq)]
pub struct EnumItem {
    pub name: Ident,
    pub variants: Vec<Ident>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct FieldDecl {
    pub name: Ident,
    pub ty: TypeExpr,
    pub span: Span,
}

/// A type as written: `real`, `int`, `bool`, `real[3]`, or a record name.
#[derive(Clone, Debug, PartialEq)]
pub enum TypeExpr {
    Real(Span),
    Int(Span),
    Bool(Span),
    /// `real[N]`
    Vector {
        len: Num,
        span: Span,
    },
    /// A record type by name.
    Named(Ident),
    /// `T[N]...` other than `real[3]` (which stays `Vector`): the element
    /// type (never itself an `Array`) and the lengths as written, outermost first.
    Array {
        elem: Box<TypeExpr>,
        dims: Vec<ArrayLen>,
        span: Span,
    },
}

/// The length of an array type: a number or the name of an `int` constant.
#[derive(Clone, Debug, PartialEq)]
pub enum ArrayLen {
    Num(Num),
    Const(Ident),
}

impl TypeExpr {
    pub fn span(&self) -> Span {
        match self {
            TypeExpr::Real(s) | TypeExpr::Int(s) | TypeExpr::Bool(s) => *s,
            TypeExpr::Vector { span, .. } | TypeExpr::Array { span, .. } => *span,
            TypeExpr::Named(i) => i.span,
        }
    }
}

/// `fn lerp(a: real, b: real, t: real) -> real { a + (b - a) * t }`
#[derive(Clone, Debug, PartialEq)]
pub struct FnItem {
    pub name: Ident,
    pub params: Vec<FieldDecl>,
    pub ret: TypeExpr,
    pub body: Block,
    pub span: Span,
}

/// `world Room { size_x: real = uniform(3.3, 5.0)  reject if ... }`
#[derive(Clone, Debug, PartialEq)]
pub struct WorldItem {
    pub name: Ident,
    pub members: Vec<WorldMember>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum WorldMember {
    /// `name: Ty = initial` — drawn in declaration order; later fields see earlier ones.
    Field {
        name: Ident,
        ty: TypeExpr,
        init: Expr,
        span: Span,
    },
    /// `reject if cond` — after all fields are drawn, a true condition redraws the world.
    Reject { cond: Expr, span: Span },
}

/// `slot net: real[3]` — a typed channel between states, empty at the start of a trial.
#[derive(Clone, Debug, PartialEq)]
pub struct SlotItem {
    pub name: Ident,
    pub ty: TypeExpr,
    pub span: Span,
}

/// `skill RobotMove(speed: real in 0.1..1) reads net writes goal -> success | exit failure { ... }`
#[derive(Clone, Debug, PartialEq)]
pub struct SkillItem {
    /// `robot skill ...`: the robot implements it; the body only simulates it
    /// (`docs/language.md`, "Robot skills").
    pub robot: bool,
    pub name: Ident,
    pub params: Vec<SkillParam>,
    pub reads: Vec<Ident>,
    pub writes: Vec<Ident>,
    pub outcomes: Vec<OutcomeDecl>,
    /// `None` for a skill declared without a body (`skill Wait -> done`), which
    /// only a builtin of the same name can implement.
    pub body: Option<Block>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SkillParam {
    pub name: Ident,
    pub ty: ParamTy,
    pub span: Span,
}

/// The type of a skill parameter, which says how many genes it takes.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamTy {
    /// `real in lo..hi` — one gene.
    Real { range: RangeLit, span: Span },
    /// `real[N] in lo..hi` — N genes.
    Vector {
        len: Num,
        range: RangeLit,
        span: Span,
    },
    /// `int in a..b` (both ends included) — one gene.
    Int { range: RangeLit, span: Span },
    /// `bool` — one gene.
    Bool { span: Span },
    /// A type name (an enum: a choice among its variants) — one gene.
    Named { name: Ident, span: Span },
    /// `ctrnn(inputs: 3, outputs: 3, hidden: 0, weights: -4..4)`, or another
    /// parameterised kind; the checker validates `kind` and its arguments.
    Kind {
        kind: Ident,
        args: Vec<KindArg>,
        span: Span,
    },
}

impl ParamTy {
    pub fn span(&self) -> Span {
        match self {
            ParamTy::Real { span, .. }
            | ParamTy::Vector { span, .. }
            | ParamTy::Int { span, .. }
            | ParamTy::Bool { span }
            | ParamTy::Named { span, .. }
            | ParamTy::Kind { span, .. } => *span,
        }
    }
}

/// `lo..hi` with signed number literals.
#[derive(Clone, Debug, PartialEq)]
pub struct RangeLit {
    pub lo: Num,
    pub hi: Num,
    pub span: Span,
}

/// `inputs: 3` or `weights: -4..4` inside a parameter kind.
#[derive(Clone, Debug, PartialEq)]
pub struct KindArg {
    pub name: Ident,
    pub value: KindValue,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum KindValue {
    Num(Num),
    Range(RangeLit),
}

/// `success` (wired: evolution picks its target) or `exit success` (ends the automaton).
#[derive(Clone, Debug, PartialEq)]
pub struct OutcomeDecl {
    pub name: Ident,
    pub exit: bool,
    pub span: Span,
}

impl OutcomeDecl {
    /// As written: `success`, or `exit success`.
    pub fn label(&self) -> String {
        if self.exit {
            format!("exit {}", self.name.name)
        } else {
            self.name.name.clone()
        }
    }
}

/// `model reachable = rbf_classifier(data: "data/reachability.csv", ...)`
#[derive(Clone, Debug, PartialEq)]
pub struct ModelItem {
    pub name: Ident,
    pub value: Expr,
    pub span: Span,
}

/// `reward found = if exit == success { 1.0 } else { 0.0 }`, `cost energy =
/// ...` or `metric in_box = ...`: one item shape, told apart by `kind`.
#[derive(Clone, Debug, PartialEq)]
pub struct RewardItem {
    pub kind: RewardKind,
    pub name: Ident,
    pub value: Expr,
    pub span: Span,
}

/// Which of the three reward-shaped items a [`RewardItem`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RewardKind {
    /// `reward`: the score the search maximises.
    #[default]
    Reward,
    /// `cost`: a reward the search minimises.
    Cost,
    /// `metric`: a measure reported beside the reward (a `bool` or a `real`).
    Metric,
}

impl RewardKind {
    /// The keyword that starts the item.
    pub fn keyword(self) -> &'static str {
        match self {
            RewardKind::Reward => "reward",
            RewardKind::Cost => "cost",
            RewardKind::Metric => "metric",
        }
    }
}

/// `evolve Explorer { world: Room  skills: A, B  population: 200 ... }`
#[derive(Clone, Debug, PartialEq)]
pub struct EvolveItem {
    pub name: Ident,
    pub settings: Vec<Setting>,
    pub span: Span,
}

/// `key: v1, v2, ...` — one value for most settings, a list for `skills`.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    pub key: Ident,
    pub values: Vec<Expr>,
    pub span: Span,
}

/// `fsa Explorer -> success | failure { start S  limit 30  reward found  state ... }`
#[derive(Clone, Debug, PartialEq)]
pub struct FsaItem {
    pub name: Ident,
    /// The automaton's own outcomes (its exits); a reusing spec sees them as outcomes.
    pub outcomes: Vec<Ident>,
    pub start: Ident,
    /// `limit N`: the transition limit when the automaton is run on its own.
    pub limit: Option<Num>,
    /// `reward name`: the reward `fsac eval` reports.
    pub reward: Option<Ident>,
    /// `success a | b`: the exits that count as success (empty: the exit
    /// named `success`).
    pub success: Vec<Ident>,
    /// `satisfies p, q`: the properties `fsac check` proves on it.
    pub satisfies: Vec<Ident>,
    pub states: Vec<StateDecl>,
    pub span: Span,
}

/// `state RobotMove_88 = RobotMove(speed: [0.25]) { success -> ExitSuccess_57 }`
#[derive(Clone, Debug, PartialEq)]
pub struct StateDecl {
    pub name: Ident,
    pub skill: Ident,
    /// Parameter values as genes in [0, 1]; each arg names a parameter.
    pub args: Vec<Arg>,
    pub transitions: Vec<Transition>,
    pub span: Span,
}

/// `outcome -> Target` or `outcome -> exit name`.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    pub outcome: Ident,
    pub target: Target,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    State(Ident),
    Exit(Ident),
}

/// `{ stmt* tail? }` — the value of a block is its tail expression.
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    pub stmts: Vec<Stmt>,
    pub tail: Option<Box<Expr>>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Stmt {
    /// `let x = e` or `let x = e else { ... }` (for an optional `e`; the block must `return`).
    Let {
        name: Ident,
        value: Expr,
        else_block: Option<Block>,
        span: Span,
    },
    /// `place = e` where place is a name, field or index expression.
    Assign {
        target: Expr,
        value: Expr,
        span: Span,
    },
    /// `return e` — in a skill body, `e` is an outcome.
    Return {
        value: Expr,
        span: Span,
    },
    /// An expression evaluated for its effect (an `if` without a value, a call).
    Expr {
        expr: Expr,
        span: Span,
    },
    /// `for var in lo..hi { }` (`hi` present) or `for var in array { }`.
    For {
        var: Ident,
        iter: Expr,
        hi: Option<Expr>,
        body: Block,
        span: Span,
    },
    Break(Span),
    Continue(Span),
}

impl Stmt {
    pub fn span(&self) -> Span {
        match self {
            Stmt::Let { span, .. }
            | Stmt::Assign { span, .. }
            | Stmt::Return { span, .. }
            | Stmt::Expr { span, .. }
            | Stmt::For { span, .. } => *span,
            Stmt::Break(span) | Stmt::Continue(span) => *span,
        }
    }
}

/// Index of an expression within its source, assigned in pre-order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct ExprId(pub u32);

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub id: ExprId,
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    Num(Num),
    Bool(bool),
    Str(String),
    Name(Ident),
    /// `[a, b, c]`
    Vector(Vec<Expr>),
    /// `[value; count]`
    Fill {
        value: Box<Expr>,
        count: Box<Expr>,
    },
    /// `(e)`, kept so printing keeps the parentheses as written.
    Paren(Box<Expr>),
    Unary {
        op: UnaryOp,
        expr: Box<Expr>,
    },
    Binary {
        op: BinaryOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    /// `f(a, b, name: c)`: a function, builtin, record constructor or model kind.
    Call {
        callee: Ident,
        args: Vec<Arg>,
    },
    /// `recv.name(args)`: a builtin method (`brain.settle`, `model.classify`).
    Method {
        receiver: Box<Expr>,
        name: Ident,
        args: Vec<Arg>,
    },
    /// `e.name`
    Field {
        expr: Box<Expr>,
        name: Ident,
    },
    /// `e[i]`
    Index {
        expr: Box<Expr>,
        index: Box<Expr>,
    },
    /// `if c { ... } else { ... }`; `else_branch` is a block, or an `if` for `else if`.
    If {
        cond: Box<Expr>,
        then_block: Block,
        else_branch: Option<Box<ElseBranch>>,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub enum ElseBranch {
    Block(Block),
    If(Expr),
}

/// A call argument, positional or named (`steps: 30`).
#[derive(Clone, Debug, PartialEq)]
pub struct Arg {
    pub name: Option<Ident>,
    pub value: Expr,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UnaryOp {
    Neg,
    Not,
}

/// Binary operators, loosest first: `??`, `||`, `&&`, `== !=`, `< <= > >=`, `+ -`, `* / %`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinaryOp {
    Coalesce,
    Or,
    And,
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
    Add,
    Sub,
    Mul,
    Div,
    Rem,
}

impl BinaryOp {
    pub fn as_str(self) -> &'static str {
        match self {
            BinaryOp::Coalesce => "??",
            BinaryOp::Or => "||",
            BinaryOp::And => "&&",
            BinaryOp::Eq => "==",
            BinaryOp::Ne => "!=",
            BinaryOp::Lt => "<",
            BinaryOp::Le => "<=",
            BinaryOp::Gt => ">",
            BinaryOp::Ge => ">=",
            BinaryOp::Add => "+",
            BinaryOp::Sub => "-",
            BinaryOp::Mul => "*",
            BinaryOp::Div => "/",
            BinaryOp::Rem => "%",
        }
    }

    /// Binding strength: higher binds tighter. All binary operators are left-associative.
    pub fn precedence(self) -> u8 {
        match self {
            BinaryOp::Coalesce => 1,
            BinaryOp::Or => 2,
            BinaryOp::And => 3,
            BinaryOp::Eq | BinaryOp::Ne => 4,
            BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge => 5,
            BinaryOp::Add | BinaryOp::Sub => 6,
            BinaryOp::Mul | BinaryOp::Div | BinaryOp::Rem => 7,
        }
    }
}

impl UnaryOp {
    pub fn as_str(self) -> &'static str {
        match self {
            UnaryOp::Neg => "-",
            UnaryOp::Not => "!",
        }
    }
}

/// A comment as written (`text` includes the `//` or `///`).
#[derive(Clone, Debug, PartialEq)]
pub struct Comment {
    pub text: String,
    pub doc: bool,
    pub span: Span,
}

/// Everything in a source that is not in the tree: comments, in source order,
/// and the offsets of blank lines (at most one is kept between two lines of code).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trivia {
    pub comments: Vec<Comment>,
    pub blank_lines: Vec<u32>,
}

impl Trivia {
    /// The `///` comments directly above the code starting at `start` (an
    /// item's span start) in `text`, in source order: a run of doc comments
    /// with nothing but line breaks and spaces between them and the code.
    pub fn doc_comments(&self, text: &str, start: u32) -> Vec<&Comment> {
        let mut i = self.comments.partition_point(|c| c.span.start < start);
        let mut next = start as usize;
        let mut run = Vec::new();
        while i > 0 {
            let c = &self.comments[i - 1];
            let between = text.get(c.span.end as usize..next).unwrap_or("x");
            // A lone CR is a line break here too (the caller may pass the raw text).
            let between = crate::source::lone_cr_as_lf(between);
            if !c.doc || !between.trim().is_empty() || between.matches('\n').count() > 1 {
                break;
            }
            run.push(c);
            next = c.span.start as usize;
            i -= 1;
        }
        run.reverse();
        run
    }
}

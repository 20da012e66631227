//! The IR: a checked program lowered for the interpreter, with every name resolved.
//!
//! Every value is a run of `f64`s of a width known at lowering time: `real`
//! and `int` take one (ints are exact up to 2^53), `bool` one (0 or 1),
//! `real[N]` N, a record the sum of its fields in declaration order. World
//! fields, locals and skill parameters are offsets into flat `f64` buffers;
//! slots and outcomes are indices. There are no names or maps in the hot path;
//! spans are kept only for run-time fault messages.

pub mod ops;

use crate::fsa::ParamKind;
use crate::source::Span;
use serde::Serialize;

/// Index of a slot in `Program::slots`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct SlotId(pub u32);

/// Index of a function in `Program::fns`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct FnId(pub u32);

/// Index of a model in `Program::models`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct ModelId(pub u32);

/// Index of an outcome name in `Program::outcomes` (names are shared by all skills).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct OutcomeId(pub u32);

/// The lowered program: everything the interpreter and the executor need.
#[derive(Clone, Debug)]
pub struct Program {
    pub world: World,
    pub slots: Vec<Slot>,
    pub fns: Vec<Function>,
    pub skills: Vec<Skill>,
    /// Every `reward`, `cost` and `metric` item of the loaded files, in item order.
    pub rewards: Vec<Reward>,
    pub models: Vec<Model>,
    /// The automata used as skills: `SkillImpl::Automaton(i)` runs `automata[i]`.
    pub automata: Vec<Automaton>,
    /// Every outcome name used by any skill, plus `timeout` and `fault`, in first-seen order.
    pub outcomes: Vec<String>,
}

/// One named piece of a flat buffer, for traces and for `fsac run`.
#[derive(Clone, Debug, Serialize)]
pub struct FieldLayout {
    /// Dotted path for record members (`table.x`).
    pub name: String,
    /// The type as it would be written (`real`, `bool`, `real[3]`).
    pub ty: String,
    pub offset: u32,
    pub width: u32,
    /// What each of its `f64`s is, for values shown outside fsac (the bridge).
    #[serde(skip)]
    pub shape: ValueShape,
}

/// What one `f64` of a value is: how it is written outside fsac (the
/// bridge's JSON: an `int` whole, a `bool` true/false, an enum by name).
#[derive(Clone, Debug, PartialEq)]
pub enum Leaf {
    Real,
    Int,
    Bool,
    Enum(std::sync::Arc<super::ty::EnumTy>),
}

/// The leaves of a value in layout order (records and arrays flattened,
/// one per `f64`), and whether it is a single scalar rather than an array
/// or a record (which are written as a list even with one leaf).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ValueShape {
    pub scalar: bool,
    pub leaves: Vec<Leaf>,
}

impl ValueShape {
    /// `real`.
    pub fn real() -> ValueShape {
        ValueShape {
            scalar: true,
            leaves: vec![Leaf::Real],
        }
    }

    /// `real[n]`.
    pub fn reals(n: usize) -> ValueShape {
        ValueShape {
            scalar: false,
            leaves: vec![Leaf::Real; n],
        }
    }
}

/// The world: its flat layout and how a random one is drawn.
#[derive(Clone, Debug)]
pub struct World {
    pub name: String,
    pub width: u32,
    /// Scalar leaves of every field, in order (records flattened).
    pub layout: Vec<FieldLayout>,
    /// Draws the fields in declaration order (a sequence of `Stmt::Store` to
    /// `Base::World`); may use locals.
    pub init: Block,
    pub n_locals: u32,
    /// Each must be `bool`; a true one redraws the whole world.
    pub rejects: Vec<Expr>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Slot {
    pub name: String,
    pub ty: String,
    pub width: u32,
    pub shape: ValueShape,
}

#[derive(Clone, Debug)]
pub struct Function {
    pub name: String,
    /// Arguments are copied into locals `0..params_width` in order.
    pub params_width: u32,
    pub n_locals: u32,
    pub body: Block,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Param {
    pub name: String,
    pub kind: ParamKind,
    /// For kinds other than `Ctrnn`: offset of its values in the state's parameter buffer.
    pub offset: u32,
}

#[derive(Clone, Debug)]
pub enum SkillImpl {
    /// A body to interpret.
    Body(Block),
    /// A nested automaton: `Program::automata[i]` (and `Checked::fsas[i]`).
    Automaton(u32),
}

#[derive(Clone, Debug)]
pub struct Skill {
    pub name: String,
    pub params: Vec<Param>,
    /// Wired outcomes in declaration order; the k-th is `Fsa` state `next[k]`.
    pub wired: Vec<OutcomeId>,
    pub exits: Vec<OutcomeId>,
    pub reads: Vec<SlotId>,
    pub writes: Vec<SlotId>,
    pub n_locals: u32,
    pub body: SkillImpl,
    pub span: Span,
}

/// A reward, a cost or a metric: each an expression scored once per trial
/// on the final world.
#[derive(Clone, Debug)]
pub struct Reward {
    pub name: String,
    pub n_locals: u32,
    /// Evaluated once per trial on the final world: a `real` (a `bool`
    /// metric's 1.0 or 0.0).
    pub body: Expr,
    pub span: Span,
    pub role: RewardRole,
}

/// What a [`Reward`] is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RewardRole {
    /// `reward`: the search maximises its mean.
    Reward,
    /// `cost`: the search minimises its mean.
    Cost,
    /// `metric` of type `bool`: reported as a rate.
    Rate,
    /// `metric` of type `real` or `int`: reported as a mean.
    Mean,
    /// A property's `world(...)` atom (a `bool`, 1.0 or 0.0), read after
    /// every step by the trials that monitor the property (`sim::monitor`);
    /// never a score nor a metric.
    Monitor,
}

impl RewardRole {
    pub fn is_metric(self) -> bool {
        matches!(self, RewardRole::Rate | RewardRole::Mean)
    }
}

/// At most this many `metric` items in one program (E0560): a trial's
/// outcome holds their values inline (`evolve::Metrics`).
pub const MAX_METRICS: usize = 8;

/// A trained model (trained at check time, from its source data).
#[derive(Clone, Debug)]
pub enum Model {
    Rbf(crate::rbf::RbfClassifier),
}

/// An `fsa` item used as a skill. Its states' `SkillId`s index
/// `Program::skills` directly; its exits are the skill's wired outcomes.
#[derive(Clone, Debug)]
pub struct Automaton {
    pub fsa: crate::fsa::Fsa,
    /// `limit N`: at most N skill executions per entry (the parent's limit also applies).
    pub limit: Option<u32>,
}

/// Where a load or store starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Base {
    World,
    Local,
    /// The running state's mapped parameter values (read only).
    Param,
}

#[derive(Clone, Debug)]
pub struct Expr {
    pub kind: ExprKind,
    /// Number of `f64`s the value takes.
    pub width: u32,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum ExprKind {
    /// A literal, folded constant, or `const` item.
    Const(Vec<f64>),
    /// `width` values from `base` at `offset`.
    Load {
        base: Base,
        offset: u32,
    },
    /// Concatenation: vector literals and record constructors.
    Pack(Vec<Expr>),
    /// `[v; N]`: `value` computed once, then its numbers `count` times over
    /// (`width` is `count × value.width`). One node whatever `count`, so the
    /// IR grows with the spec's text, not with its arrays.
    Fill {
        value: Box<Expr>,
        count: u32,
    },
    /// `width` values at a fixed `offset` inside `expr` (field access, constant index).
    Extract {
        expr: Box<Expr>,
        offset: u32,
    },
    /// One element (of `width` numbers) of an array at a computed index; out
    /// of range is a fault.
    Index {
        expr: Box<Expr>,
        index: Box<Expr>,
    },
    Unary {
        op: UnOp,
        expr: Box<Expr>,
    },
    /// Scalar operators; `And`/`Or` short-circuit. `Eq`/`Ne` compare all values.
    /// Wider than one number (`Add`, `Sub`, `Mul`, `Div` only): element by
    /// element, an operand of width 1 applying to every element of the other.
    Binary {
        op: BinOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    Call {
        func: FnId,
        args: Vec<Expr>,
    },
    /// Calls of functions of one expression replaced by the callee's
    /// expression (by `sim::inline`; the checker never builds it). Every
    /// call is a step of the trial, inlined or not: this takes one step per
    /// span of `calls`, in order, then computes `body`. The calls are in the
    /// order the call would take their steps: those of its arguments (pure
    /// and unable to fault otherwise, so stepping before them is the same),
    /// its own (this node's span), then those at the start of its body.
    Inlined {
        calls: Vec<Span>,
        body: Box<Expr>,
    },
    Builtin {
        func: Builtin,
        args: Vec<Expr>,
    },
    /// `brain.settle(input, steps: n)` on the running state's parameter `param` (a ctrnn).
    Settle {
        param: u32,
        input: Box<Expr>,
        steps: Box<Expr>,
    },
    /// `model.classify(input)`: the class index as a real.
    Classify {
        model: ModelId,
        input: Box<Expr>,
    },
    /// `slot ?? default`
    Coalesce {
        slot: SlotId,
        default: Box<Expr>,
    },
    If {
        cond: Box<Expr>,
        then_block: Block,
        else_block: Option<Block>,
    },
    Block(Block),
    /// An outcome as a value (skill bodies return them; rewards compare with them).
    Outcome(OutcomeId),
    /// In a reward: the outcome the trial ended with (an exit, `timeout` or `fault`).
    Ending,
    /// In a reward: skill executions in the trial.
    Transitions,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnOp {
    Neg,
    Not,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    /// Real division.
    Div,
    /// Integer division, truncating; division by zero is a fault.
    IntDiv,
    /// Remainder with the sign of the dividend (as Rust's `%`).
    Rem,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
}

/// Natively implemented functions. Random draws take the trial's stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum Builtin {
    Sqrt,
    Abs,
    Sin,
    Cos,
    Tan,
    Atan2,
    Exp,
    Ln,
    Pow,
    Hypot,
    Min,
    Max,
    Clamp,
    Floor,
    Ceil,
    /// `uniform(lo, hi)` = `rng::uniform`.
    Uniform,
    /// `normal(mean, sd)`.
    Normal,
    /// `random_unit(n)`: n draws in [0, 1); `n` must be a constant (the width).
    RandomUnit,
    /// `chance(p)`: true with probability p.
    Chance,
    /// `uniform_int(lo, hi)`: a whole number from lo to hi, both included.
    UniformInt,
    /// `int(x)`: x truncated toward zero.
    Trunc,
    /// `round(x)`: the nearest whole number, halves away from zero.
    Round,
    /// The builtins over whole arrays (`Builtin::over_arrays`); the argument is
    /// an array of numbers (for `Dot`, two of one length).
    Sum,
    MinOf,
    MaxOf,
    ArgMin,
    ArgMax,
    Any,
    All,
    /// `count(a)`: how many elements of a `bool[N]` are true.
    Count,
    Dot,
    Norm,
}

impl Builtin {
    /// How many one-number arguments it takes; `None` for `random_unit`,
    /// whose argument is its width (a constant), not a value.
    pub fn arity(self) -> Option<usize> {
        Some(match self {
            Builtin::Atan2
            | Builtin::Pow
            | Builtin::Hypot
            | Builtin::Min
            | Builtin::Max
            | Builtin::Uniform
            | Builtin::Normal => 2,
            Builtin::Clamp => 3,
            Builtin::UniformInt => 2,
            Builtin::Trunc | Builtin::Round => 1,
            Builtin::RandomUnit => return None,
            Builtin::Sqrt
            | Builtin::Abs
            | Builtin::Sin
            | Builtin::Cos
            | Builtin::Tan
            | Builtin::Exp
            | Builtin::Ln
            | Builtin::Floor
            | Builtin::Ceil
            | Builtin::Chance => 1,
            Builtin::Sum
            | Builtin::MinOf
            | Builtin::MaxOf
            | Builtin::ArgMin
            | Builtin::ArgMax
            | Builtin::Any
            | Builtin::All
            | Builtin::Count
            | Builtin::Dot
            | Builtin::Norm => return None,
        })
    }

    /// Whether its arguments are whole arrays (pushed, then reduced by
    /// `ops::reduce`): the builtins without an arity but `random_unit`.
    pub fn over_arrays(self) -> bool {
        self.arity().is_none() && self != Builtin::RandomUnit
    }
}

#[derive(Clone, Debug)]
pub struct Block {
    pub stmts: Vec<Stmt>,
    pub tail: Option<Box<Expr>>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum Stmt {
    /// Store `value` into locals at `offset`.
    Let {
        offset: u32,
        value: Expr,
    },
    /// `let x = slot else { ... }`: copy the slot into locals at `offset`, or
    /// run `else_block` (which always returns) when the slot is empty.
    LetElse {
        offset: u32,
        slot: SlotId,
        else_block: Block,
    },
    /// Store into a world field or local at `offset`, moved by each index
    /// step in order (`grid[i][j]`, `toys[i].held`).
    Store {
        base: Base,
        offset: u32,
        index: Vec<IndexStep>,
        value: Expr,
        span: Span,
    },
    /// Write a whole slot (it becomes set).
    WriteSlot {
        slot: SlotId,
        value: Expr,
    },
    /// In skills the value is an outcome; in functions, the result.
    Return(Expr),
    Expr(Expr),
    /// `for`: the int local at `var` takes `lo`, `lo + 1`, ... up to `hi`
    /// excluded (both evaluated once, `lo` first); more than
    /// `limits::MAX_LOOP_ITERATIONS` is a fault at `span`. The body has no tail.
    For {
        var: u32,
        lo: Expr,
        hi: Expr,
        body: Block,
        span: Span,
    },
    /// Ends the innermost `for`.
    Break,
    /// Goes on with the next iteration of the innermost `for`.
    Continue,
}

/// One computed index of a store: the element `index` (bounds-checked
/// against `len`) moves the destination by `index * stride` numbers.
#[derive(Clone, Debug)]
pub struct IndexStep {
    pub index: Expr,
    pub len: u32,
    pub stride: u32,
}

impl Program {
    /// The expression and statement nodes of every body (the world's draw
    /// and rejects, functions, skills, rewards): the size of the IR, which
    /// grows with the spec's text and not with the values it builds.
    pub fn node_count(&self) -> usize {
        let skills = self.skills.iter().map(|s| match &s.body {
            SkillImpl::Body(b) => b.node_count(),
            SkillImpl::Automaton(_) => 0,
        });
        self.world.init.node_count()
            + self
                .world
                .rejects
                .iter()
                .map(Expr::node_count)
                .sum::<usize>()
            + self.fns.iter().map(|f| f.body.node_count()).sum::<usize>()
            + skills.sum::<usize>()
            + self
                .rewards
                .iter()
                .map(|r| r.body.node_count())
                .sum::<usize>()
    }
}

impl Block {
    /// Its statements and expressions, nested ones included.
    pub fn node_count(&self) -> usize {
        let stmts: usize = self
            .stmts
            .iter()
            .map(|s| {
                1 + match s {
                    Stmt::Let { value, .. }
                    | Stmt::WriteSlot { value, .. }
                    | Stmt::Return(value)
                    | Stmt::Expr(value) => value.node_count(),
                    Stmt::LetElse { else_block, .. } => else_block.node_count(),
                    Stmt::Store { index, value, .. } => {
                        index.iter().map(|s| s.index.node_count()).sum::<usize>()
                            + value.node_count()
                    }
                    Stmt::For { lo, hi, body, .. } => {
                        lo.node_count() + hi.node_count() + body.node_count()
                    }
                    Stmt::Break | Stmt::Continue => 0,
                }
            })
            .sum();
        stmts + self.tail.as_deref().map_or(0, Expr::node_count)
    }
}

impl Expr {
    /// This node and the nodes under it.
    pub fn node_count(&self) -> usize {
        1 + match &self.kind {
            ExprKind::Const(_)
            | ExprKind::Load { .. }
            | ExprKind::Outcome(_)
            | ExprKind::Ending
            | ExprKind::Transitions => 0,
            ExprKind::Pack(v)
            | ExprKind::Call { args: v, .. }
            | ExprKind::Builtin { args: v, .. } => v.iter().map(Expr::node_count).sum(),
            ExprKind::Extract { expr, .. }
            | ExprKind::Unary { expr, .. }
            | ExprKind::Classify { input: expr, .. }
            | ExprKind::Coalesce { default: expr, .. }
            | ExprKind::Fill { value: expr, .. }
            | ExprKind::Inlined { body: expr, .. } => expr.node_count(),
            ExprKind::Index { expr: a, index: b }
            | ExprKind::Binary { lhs: a, rhs: b, .. }
            | ExprKind::Settle {
                input: a, steps: b, ..
            } => a.node_count() + b.node_count(),
            ExprKind::If {
                cond,
                then_block,
                else_block,
            } => {
                cond.node_count()
                    + then_block.node_count()
                    + else_block.as_ref().map_or(0, Block::node_count)
            }
            ExprKind::Block(b) => b.node_count(),
        }
    }
}

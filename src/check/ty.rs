//! The checker's types: what a value is, how wide it is in the IR, how it is written.

/// Index of a record type in the checker's record list.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RecordId(pub u32);

/// An `enum` type: its name and variants; a value is the variant's index.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct EnumTy {
    pub name: String,
    pub variants: Vec<String>,
}

/// The type of a value.
#[derive(Clone, Debug, PartialEq)]
pub enum Ty {
    Real,
    Int,
    Bool,
    /// `real[N]`: the one array kind the paper's specs use (kept apart so
    /// their checks and messages stay exactly as they were).
    Vector(u32),
    /// `T[N]` for any other element type (`Ty::array` builds it, and gives
    /// `Vector` for `real[N]`). Elements are laid out one after the other.
    Array(Box<Ty>, u32),
    Record(RecordId),
    Enum(std::sync::Arc<EnumTy>),
    Outcome,
    Str,
    /// What a block without a value has (an `if` without `else`, a statement).
    Unit,
    /// A block that always returns: it fits any expected type.
    Never,
    /// Something already reported; fits everything so one mistake gives one error.
    Error,
}

/// A record type: fields in declaration order, flattened in that order.
#[derive(Clone, Debug)]
pub struct Record {
    pub name: String,
    pub fields: Vec<(String, Ty)>,
    pub width: u32,
    /// The flattened size: its width, with each nested record counting at
    /// least 1 (an empty record is no `f64` but still work to lay out).
    /// At most `limits::MAX_VALUE_WIDTH`, so `width` cannot overflow either.
    pub size: u32,
}

impl Ty {
    /// The type `elem[n]`: `real[n]` is a `Vector`, every other element type an `Array`.
    pub fn array(elem: Ty, n: u32) -> Ty {
        match elem {
            Ty::Real => Ty::Vector(n),
            t => Ty::Array(Box::new(t), n),
        }
    }

    /// The element type and length of an array type (`real[N]` included).
    pub fn elements(&self) -> Option<(Ty, u32)> {
        match self {
            Ty::Vector(n) => Some((Ty::Real, *n)),
            Ty::Array(t, n) => Some(((**t).clone(), *n)),
            _ => None,
        }
    }

    pub fn is_numeric(&self) -> bool {
        matches!(self, Ty::Real | Ty::Int)
    }

    /// True for types that do not deserve a further error (already reported or unreachable).
    pub fn is_quiet(&self) -> bool {
        matches!(self, Ty::Error | Ty::Never)
    }

    /// Number of `f64`s a value of this type takes.
    pub fn width(&self, records: &[Record]) -> u32 {
        match self {
            Ty::Real | Ty::Int | Ty::Bool | Ty::Enum(_) | Ty::Outcome => 1,
            Ty::Vector(n) => *n,
            // Bounded by `limits::MAX_VALUE_WIDTH` when the type is resolved.
            Ty::Array(t, n) => t.width(records).saturating_mul(*n),
            Ty::Record(r) => records.get(r.0 as usize).map_or(0, |r| r.width),
            Ty::Str | Ty::Unit | Ty::Never | Ty::Error => 0,
        }
    }

    /// What each `f64` of a value of this type is, in layout order.
    pub fn shape(&self, records: &[Record]) -> super::ir::ValueShape {
        let mut leaves = Vec::new();
        self.push_leaves(records, &mut leaves);
        super::ir::ValueShape {
            scalar: matches!(self, Ty::Real | Ty::Int | Ty::Bool | Ty::Enum(_)),
            leaves,
        }
    }

    fn push_leaves(&self, records: &[Record], out: &mut Vec<super::ir::Leaf>) {
        use super::ir::Leaf;
        match self {
            Ty::Int => out.push(Leaf::Int),
            Ty::Bool => out.push(Leaf::Bool),
            Ty::Enum(e) => out.push(Leaf::Enum(e.clone())),
            // Widths are bounded by `limits::MAX_VALUE_WIDTH`, so this is too.
            Ty::Array(t, n) => {
                for _ in 0..*n {
                    t.push_leaves(records, out);
                }
            }
            Ty::Record(r) => {
                for (_, t) in records.get(r.0 as usize).map_or(&[][..], |r| &r.fields) {
                    t.push_leaves(records, out);
                }
            }
            // `real`, `real[N]`, and one real per `f64` of anything else.
            t => out.extend((0..t.width(records)).map(|_| Leaf::Real)),
        }
    }

    /// The flattened size (see `Record::size`), without laying anything out.
    pub fn size(&self, records: &[Record]) -> u32 {
        match self {
            Ty::Record(r) => records.get(r.0 as usize).map_or(0, |r| r.size),
            Ty::Array(t, n) => t.size(records).max(1).saturating_mul(*n),
            _ => self.width(records),
        }
    }

    /// The type as a user would write it.
    pub fn name(&self, records: &[Record]) -> String {
        match self {
            Ty::Real => "real".into(),
            Ty::Int => "int".into(),
            Ty::Bool => "bool".into(),
            Ty::Vector(n) => format!("real[{n}]"),
            Ty::Array(t, n) => {
                // `int[3][2]`: the lengths in index order, outermost first.
                let mut lens = vec![*n];
                let mut elem = &**t;
                while let Ty::Array(inner, m) = elem {
                    lens.push(*m);
                    elem = inner;
                }
                let (base, last) = match elem {
                    Ty::Vector(m) => ("real".to_string(), Some(*m)),
                    t => (t.name(records), None),
                };
                lens.extend(last);
                let dims: String = lens.iter().map(|n| format!("[{n}]")).collect();
                format!("{base}{dims}")
            }
            Ty::Record(r) => records
                .get(r.0 as usize)
                .map_or_else(|| "?".into(), |r| r.name.clone()),
            Ty::Enum(e) => e.name.clone(),
            Ty::Outcome => "outcome".into(),
            Ty::Str => "string".into(),
            Ty::Unit => "()".into(),
            Ty::Never => "!".into(),
            Ty::Error => "{unknown}".into(),
        }
    }

    /// Whether a value of type `found` may be used where `self` is expected
    /// (`int` converts to `real`; quiet types fit anything).
    pub fn accepts(&self, found: &Ty) -> bool {
        self == found
            || found.is_quiet()
            || self.is_quiet()
            || (*self == Ty::Real && *found == Ty::Int)
            // Element by element: an `int[3]` is a `real[3]` (the same numbers).
            || match (self.elements(), found.elements()) {
                (Some((a, n)), Some((b, m))) => n == m && a.accepts(&b),
                _ => false,
            }
    }

    /// The common type of two branches, if any.
    pub fn join(&self, other: &Ty) -> Option<Ty> {
        match (self, other) {
            (Ty::Never, t) | (t, Ty::Never) => Some(t.clone()),
            (Ty::Error, _) | (_, Ty::Error) => Some(Ty::Error),
            (Ty::Int, Ty::Real) | (Ty::Real, Ty::Int) => Some(Ty::Real),
            (a, b) if a == b => Some(a.clone()),
            _ => match (self.elements(), other.elements()) {
                (Some((a, n)), Some((b, m))) if n == m => a.join(&b).map(|t| Ty::array(t, n)),
                _ => None,
            },
        }
    }
}

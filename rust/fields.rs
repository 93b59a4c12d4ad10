//! Field tables: each parameter set (a trowel, a model, a world, a scenario, the closed
//! loop's settings) declares its fields once, with [`fields!`]: name, type, default,
//! check and a line of doc. The macro writes the plain struct (so the simulator and the
//! planners read `model.capacity` as before), its `Default`, its `validate` and a
//! [`Table`] impl that reads and writes a field by name. The Python bindings derive
//! constructor keywords, attributes, `repr`, `as_dict`, pickling, equality, hashing and
//! `replace` from that table, so adding a field is one line here.

use crate::error::{at_least, count_within, finite, positive, within, Result};

/// A field's value, whatever its type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    Real(f64),
    /// A real number or nothing (`None` in Python), e.g. "the trowel's own".
    MaybeReal(Option<f64>),
    Count(usize),
    Flag(bool),
    /// A range `[lo, hi]`.
    Range([f64; 2]),
    /// A seed or other whole number below 2⁶⁴, unchecked.
    Seed(u64),
    /// One of the names of a [`Kind::Choice`].
    Choice(&'static str),
}

/// A field's type, as the bindings convert and the stub writes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Real,
    MaybeReal,
    Count,
    Flag,
    Range,
    Seed,
    /// One of these names (an enum such as PLASTR's initialisation).
    Choice(&'static [&'static str]),
}

impl Kind {
    /// The type as the Python stub writes it.
    pub fn python(self) -> &'static str {
        match self {
            Kind::Real => "float",
            Kind::MaybeReal => "Optional[float]",
            Kind::Count | Kind::Seed => "int",
            Kind::Flag => "bool",
            Kind::Range => "Tuple[float, float]",
            Kind::Choice(_) => "str",
        }
    }
}

/// What a field's value must satisfy; the error names the field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Check {
    /// Anything of the field's type (a switch, a seed).
    Any,
    /// Finite and > 0, at most `max`.
    Positive { max: f64 },
    /// In `[min, max]` (NaN lies nowhere).
    Within { min: f64, max: f64 },
    /// A count in `min..=max`.
    Count { min: usize, max: usize },
    /// A range `[lo, hi]` with 0 ≤ lo ≤ hi ≤ max, both finite.
    Range { max: f64 },
    /// Finite and ≥ 0 (infinity refused as not finite, unlike `NON_NEGATIVE`): noise,
    /// cost weights, tolerances.
    FiniteNonNegative,
}

impl Check {
    /// Finite and ≥ 0, no upper bound.
    pub const NON_NEGATIVE: Check = Check::Within {
        min: 0.0,
        max: f64::INFINITY,
    };
    /// A fraction in [0, 1].
    pub const FRACTION: Check = Check::Within { min: 0.0, max: 1.0 };
    /// Finite and > 0, no upper bound.
    pub const POSITIVE: Check = Check::Positive { max: f64::INFINITY };

    /// `value` checked, the error naming `name`; `None` of a maybe-real passes.
    pub fn apply(self, name: &'static str, value: Value) -> Result<()> {
        match (self, value) {
            (Check::Any, _) | (_, Value::MaybeReal(None)) => Ok(()),
            (Check::Positive { max }, Value::Real(v) | Value::MaybeReal(Some(v))) => {
                positive(name, v)?;
                within(name, v, 0.0, max).map(drop)
            }
            (Check::Within { min, max }, Value::Real(v) | Value::MaybeReal(Some(v))) => {
                within(name, v, min, max).map(drop)
            }
            (Check::Count { min, max }, Value::Count(n)) => {
                at_least(name, n, min)?;
                count_within(name, n, min, max).map(drop)
            }
            (Check::Range { max }, Value::Range([lo, hi])) => {
                for v in [lo, hi] {
                    finite(name, v)?;
                    within(name, v, 0.0, max)?;
                }
                within(name, lo, 0.0, hi).map(drop)
            }
            (Check::FiniteNonNegative, Value::Real(v) | Value::MaybeReal(Some(v))) => {
                finite(name, v)?;
                within(name, v, 0.0, f64::INFINITY).map(drop)
            }
            (check, value) => unreachable!("check {check:?} declared for a field of value {value:?}"),
        }
    }

    /// The bounds `(min, max)` a value must lie in, where the check has them (for the
    /// bindings' table export; `Positive`'s min is exclusive).
    pub fn bounds(self) -> Option<(f64, f64)> {
        match self {
            Check::Any => None,
            Check::Positive { max } => Some((0.0, max)),
            Check::Within { min, max } => Some((min, max)),
            Check::Count { min, max } => Some((min as f64, max as f64)),
            Check::Range { max } => Some((0.0, max)),
            Check::FiniteNonNegative => Some((0.0, f64::INFINITY)),
        }
    }
}

/// Where a calibration searches a field: `[lo, hi]` absolute, or as factors on the
/// nominal value on a log scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Search {
    pub lo: f64,
    pub hi: f64,
    pub log: bool,
}

impl Search {
    pub const fn linear(lo: f64, hi: f64) -> Self {
        Self { lo, hi, log: false }
    }
    pub const fn factor(lo: f64, hi: f64) -> Self {
        Self { lo, hi, log: true }
    }
}

/// One field of a table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Field {
    pub name: &'static str,
    /// The name errors give: the field's, prefixed with its set's where names repeat
    /// across sets ("trowel b", "model b").
    pub error_name: &'static str,
    pub kind: Kind,
    pub check: Check,
    /// The field's doc comment.
    pub doc: &'static str,
    /// Where a calibration searches it, for the fields a calibration fits.
    pub search: Option<Search>,
}

/// A parameter set declared with [`fields!`].
pub trait Table: Sized + Copy + Default + PartialEq + 'static {
    /// The set's name (the Rust struct's).
    const NAME: &'static str;
    /// Every field, in declaration order.
    fn fields() -> &'static [Field];
    /// The value of field `name`; `None`: no such field.
    fn get(&self, name: &str) -> Option<Value>;
    /// Sets field `name` (unchecked: call `validate`); `Err(false)`: no such field,
    /// `Err(true)`: a value of another kind.
    fn set(&mut self, name: &str, value: Value) -> std::result::Result<(), bool>;
    /// Checks every field, then the checks across fields; the error names the first bad
    /// field.
    fn validate(&self) -> Result<()>;

    /// Every field's value, in declaration order.
    fn values(&self) -> Vec<(&'static Field, Value)> {
        Self::fields()
            .iter()
            .map(|f| (f, self.get(f.name).expect("a declared field")))
            .collect()
    }
}

/// A Rust type a field may have.
pub trait FieldType: Sized + Copy {
    const KIND: Kind;
    fn to_value(self) -> Value;
    fn from_value(value: Value) -> Option<Self>;
}

macro_rules! field_type {
    ($($t:ty => $kind:ident),* $(,)?) => {$(
        impl FieldType for $t {
            const KIND: Kind = Kind::$kind;
            fn to_value(self) -> Value {
                Value::$kind(self)
            }
            fn from_value(value: Value) -> Option<Self> {
                match value {
                    Value::$kind(v) => Some(v),
                    _ => None,
                }
            }
        }
    )*};
}

field_type!(f64 => Real, Option<f64> => MaybeReal, usize => Count, bool => Flag, [f64; 2] => Range, u64 => Seed);

/// Checks every field of `table` by its table's check.
pub fn check_fields<T: Table>(table: &T) -> Result<()> {
    for (field, value) in table.values() {
        field.check.apply(field.error_name, value)?;
    }
    Ok(())
}

/// Declares a parameter set: the struct with its documented public fields, its
/// `Default` (the values after `=`), `validate` (each field's check, then the `also`
/// function across fields) and its [`Table`]. Errors name a field `prefix` + its name.
/// The fields in an optional `extra { name: Type = default; }` block after the table are
/// plain struct fields outside the table (state a binding sets its own way, such as the
/// elite search's mechanisms); they take part in `Default` and equality only.
///
/// ```ignore
/// fields! {
///     /// A trowel.
///     #[derive(Debug, Clone, Copy, PartialEq)]
///     pub struct Trowel("trowel ") {
///         /// Trailing-edge width w.
///         width: f64 = 0.28, Check::Positive { max: MAX_SIZE };
///     }
///     also check_pitch;
/// }
/// ```
#[macro_export]
macro_rules! fields {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident($prefix:literal) {
            $(
                $(#[doc = $doc:literal])*
                $field:ident: $ty:ty = $default:expr, $check:expr $(, search $search:expr)?;
            )*
        }
        $(extra {
            $(
                $(#[doc = $xdoc:literal])*
                $xfield:ident: $xty:ty = $xdefault:expr;
            )*
        })?
        $(also $also:path;)?
    ) => {
        $(#[$meta])*
        $vis struct $name {
            $($(#[doc = $doc])* pub $field: $ty,)*
            $($($(#[doc = $xdoc])* pub $xfield: $xty,)*)?
        }

        impl Default for $name {
            fn default() -> Self {
                Self { $($field: $default,)* $($($xfield: $xdefault,)*)? }
            }
        }

        impl $name {
            /// Every field, in declaration order.
            pub const FIELDS: &'static [$crate::fields::Field] = &[$($crate::fields::Field {
                name: stringify!($field),
                error_name: concat!($prefix, stringify!($field)),
                kind: <$ty as $crate::fields::FieldType>::KIND,
                check: $check,
                doc: $crate::fields!(@doc $($doc)*),
                search: $crate::fields!(@search $($search)?),
            },)*];

            /// Checks every field, then the checks across fields; the error names the
            /// first bad field.
            pub fn validate(&self) -> $crate::Result<()> {
                $crate::fields::check_fields(self)?;
                $($also(self)?;)?
                Ok(())
            }
        }

        impl $crate::fields::Table for $name {
            const NAME: &'static str = stringify!($name);

            fn fields() -> &'static [$crate::fields::Field] {
                Self::FIELDS
            }

            fn get(&self, name: &str) -> Option<$crate::fields::Value> {
                match name {
                    $(stringify!($field) => Some($crate::fields::FieldType::to_value(self.$field)),)*
                    _ => None,
                }
            }

            fn set(&mut self, name: &str, value: $crate::fields::Value) -> std::result::Result<(), bool> {
                match name {
                    $(stringify!($field) => {
                        self.$field = $crate::fields::FieldType::from_value(value).ok_or(true)?;
                        Ok(())
                    })*
                    _ => Err(false),
                }
            }

            fn validate(&self) -> $crate::Result<()> {
                $name::validate(self)
            }
        }
    };
    (@doc) => { "" };
    (@doc $first:literal $($rest:literal)*) => { concat!($first $(, "\n", $rest)*) };
    (@search) => { None };
    (@search $search:expr) => { Some($search) };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Error;

    fn ordered(t: &Demo) -> Result<()> {
        if t.lo > t.hi {
            return Err(Error::OutOfRange {
                name: "demo lo",
                value: t.lo,
                min: 0.0,
                max: t.hi,
            });
        }
        Ok(())
    }

    fields! {
        /// A table to test the macro on.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct Demo("demo ") {
            /// A length.
            /// In metres.
            length: f64 = 0.5, Check::Positive { max: 2.0 }, search Search::factor(0.5, 2.0);
            maybe: Option<f64> = None, Check::FRACTION;
            count: usize = 3, Check::Count { min: 1, max: 9 };
            on: bool = true, Check::Any;
            range: [f64; 2] = [0.1, 0.2], Check::Range { max: 1.0 };
            seed: u64 = 7, Check::Any;
            lo: f64 = 0.0, Check::NON_NEGATIVE;
            hi: f64 = 1.0, Check::NON_NEGATIVE;
            shape: Shape = Shape::Round, Check::Any;
            noise: f64 = 0.0, Check::FiniteNonNegative;
        }
        extra {
            /// Outside the table.
            state: u8 = 9;
        }
        also ordered;
    }

    #[derive(Debug, Clone, Copy, PartialEq)]
    pub enum Shape {
        Round,
        Flat,
    }

    impl FieldType for Shape {
        const KIND: Kind = Kind::Choice(&["round", "flat"]);
        fn to_value(self) -> Value {
            Value::Choice(if self == Shape::Round { "round" } else { "flat" })
        }
        fn from_value(value: Value) -> Option<Self> {
            match value {
                Value::Choice("round") => Some(Shape::Round),
                Value::Choice("flat") => Some(Shape::Flat),
                _ => None,
            }
        }
    }

    #[test]
    fn choices_and_extra_fields() {
        let mut d = Demo::default();
        assert_eq!(d.state, 9);
        assert_eq!(d.get("shape"), Some(Value::Choice("round")));
        assert_eq!(d.get("state"), None, "an extra field is not in the table");
        d.set("shape", Value::Choice("flat")).unwrap();
        assert_eq!(d.shape, Shape::Flat);
        assert_eq!(d.set("shape", Value::Choice("square")), Err(true));
        assert_eq!(Demo::FIELDS[8].kind.python(), "str");
        let err = Demo {
            noise: f64::INFINITY,
            ..Demo::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(err.starts_with("demo noise must be finite"), "{err}");
        let err = Demo {
            noise: -0.5,
            ..Demo::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(err.starts_with("demo noise must lie in"), "{err}");
    }

    #[test]
    fn the_table_lists_every_field_in_order_with_its_kind_and_doc() {
        let names: Vec<_> = Demo::FIELDS.iter().map(|f| f.name).collect();
        assert_eq!(
            names,
            ["length", "maybe", "count", "on", "range", "seed", "lo", "hi", "shape", "noise"]
        );
        let kinds: Vec<_> = Demo::FIELDS.iter().map(|f| f.kind).collect();
        use Kind::*;
        let shape = Choice(&["round", "flat"]);
        assert_eq!(
            kinds,
            [Real, MaybeReal, Count, Flag, Range, Seed, Real, Real, shape, Real]
        );
        assert_eq!(Demo::FIELDS[0].doc, " A length.\n In metres.");
        assert_eq!(Demo::FIELDS[1].doc, "");
        assert_eq!(Demo::FIELDS[0].error_name, "demo length");
        assert_eq!(Demo::FIELDS[0].search, Some(Search::factor(0.5, 2.0)));
        assert_eq!(Demo::FIELDS[1].search, None);
        assert_eq!(<Demo as Table>::NAME, "Demo");
    }

    #[test]
    fn get_and_set_by_name_reach_the_plain_fields() {
        let mut d = Demo::default();
        assert_eq!(d.get("count"), Some(Value::Count(3)));
        assert_eq!(d.get("maybe"), Some(Value::MaybeReal(None)));
        assert_eq!(d.get("nothing"), None);
        d.set("length", Value::Real(1.5)).unwrap();
        d.set("maybe", Value::MaybeReal(Some(0.25))).unwrap();
        d.set("range", Value::Range([0.0, 0.5])).unwrap();
        assert_eq!((d.length, d.maybe, d.range), (1.5, Some(0.25), [0.0, 0.5]));
        assert_eq!(d.set("length", Value::Count(1)), Err(true));
        assert_eq!(d.set("nothing", Value::Real(1.0)), Err(false));
        assert_eq!(d.values().len(), Demo::FIELDS.len());
        assert_eq!(d.values()[0].1, Value::Real(1.5));
    }

    #[test]
    fn validate_applies_each_check_and_names_the_field() {
        Demo::default().validate().unwrap();
        let bad = [
            (
                Demo {
                    length: 0.0,
                    ..Demo::default()
                },
                "demo length must be positive",
            ),
            (
                Demo {
                    length: 3.0,
                    ..Demo::default()
                },
                "demo length must lie in",
            ),
            (
                Demo {
                    length: f64::NAN,
                    ..Demo::default()
                },
                "demo length must be finite",
            ),
            (
                Demo {
                    maybe: Some(1.5),
                    ..Demo::default()
                },
                "demo maybe must lie in",
            ),
            (
                Demo {
                    count: 0,
                    ..Demo::default()
                },
                "demo count must be at least 1",
            ),
            (
                Demo {
                    count: 10,
                    ..Demo::default()
                },
                "demo count must lie in 1..=9",
            ),
            (
                Demo {
                    range: [0.3, 0.2],
                    ..Demo::default()
                },
                "demo range must lie in [0.0, 0.2]",
            ),
            (
                Demo {
                    range: [0.0, f64::INFINITY],
                    ..Demo::default()
                },
                "demo range must be finite",
            ),
            (
                Demo {
                    lo: -1.0,
                    ..Demo::default()
                },
                "demo lo must lie in [0.0, inf]",
            ),
            (
                Demo {
                    lo: 2.0,
                    ..Demo::default()
                },
                "demo lo must lie in [0.0, 1.0]",
            ),
        ];
        for (d, msg) in bad {
            let err = d.validate().unwrap_err().to_string();
            assert!(err.starts_with(msg), "{err} should start with {msg}");
        }
        // a maybe-real's None passes any check; Any passes anything
        Demo {
            maybe: None,
            seed: u64::MAX,
            on: false,
            ..Demo::default()
        }
        .validate()
        .unwrap();
    }

    #[test]
    fn bounds_are_exported_for_the_checks_that_have_them() {
        assert_eq!(Check::Any.bounds(), None);
        assert_eq!(Check::Positive { max: 2.0 }.bounds(), Some((0.0, 2.0)));
        assert_eq!(Check::Count { min: 1, max: 9 }.bounds(), Some((1.0, 9.0)));
        assert_eq!(Kind::MaybeReal.python(), "Optional[float]");
    }
}

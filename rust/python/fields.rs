//! The one binding of a field table ([`crate::fields`]): a frozen Python class over a
//! [`Table`] gets its constructor keywords, attributes, `repr`, `as_dict`, pickling,
//! equality, hash and `replace` from the table, and [`table`] exports one as data (for
//! the tests and the stub).

use pyo3::prelude::*;
use pyo3::types::{PyCFunction, PyDict, PyList, PyTuple, PyType};

use super::convert;
use super::errors::{type_error, value_error};
use crate::fields::{Field, Kind, Table, Value};

/// A frozen pyclass that is a thin shell over one table.
pub trait FieldClass: pyo3::PyClass<Frozen = pyo3::pyclass::boolean_struct::True> + Sync {
    type Core: Table;
    /// The class's Python name, as errors and `repr` give it.
    const PY_NAME: &'static str;
    fn core(&self) -> &Self::Core;
    fn wrap(core: Self::Core) -> Self;
}

/// `value` as a Python object.
pub fn to_py<'py>(py: Python<'py>, value: Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Real(v) => v.into_pyobject(py)?.into_any(),
        Value::MaybeReal(v) => v.into_pyobject(py)?.into_any(),
        Value::Count(v) => v.into_pyobject(py)?.into_any(),
        Value::Flag(v) => pyo3::types::PyBool::new(py, v).to_owned().into_any(),
        Value::Range([lo, hi]) => (lo, hi).into_pyobject(py)?.into_any(),
        Value::Seed(v) => v.into_pyobject(py)?.into_any(),
        Value::Choice(v) => v.into_pyobject(py)?.into_any(),
    })
}

/// `obj` as a value of `field`'s kind; the error names the field.
pub fn from_py(obj: &Bound<'_, PyAny>, field: &Field) -> PyResult<Value> {
    let name = field.name;
    Ok(match field.kind {
        Kind::Real => Value::Real(convert::real(obj, name)?),
        Kind::MaybeReal if obj.is_none() => Value::MaybeReal(None),
        Kind::MaybeReal => Value::MaybeReal(Some(convert::real(obj, name)?)),
        Kind::Count => Value::Count(convert::count(obj, name)?),
        Kind::Flag => {
            if !obj.is_instance_of::<pyo3::types::PyBool>() {
                return Err(type_error(format!(
                    "{name} must be a bool, got {}",
                    convert::type_name(obj)
                )));
            }
            Value::Flag(obj.is_truthy()?)
        }
        Kind::Range => Value::Range(convert::reals::<2>(obj, name, "a range (lo, hi)")?),
        Kind::Seed => Value::Seed(convert::index(obj, name)?),
        Kind::Choice(names) => {
            let Ok(given) = obj.extract::<String>() else {
                return Err(type_error(format!(
                    "{name} must be a str, got {}",
                    convert::type_name(obj)
                )));
            };
            let Some(chosen) = names.iter().find(|n| **n == given) else {
                let quoted: Vec<String> = names.iter().map(|n| format!("'{n}'")).collect();
                let (last, rest) = quoted.split_last().expect("a choice has names");
                let choices = if rest.is_empty() {
                    last.clone()
                } else {
                    format!("{} or {last}", rest.join(", "))
                };
                return Err(value_error(format!("{name} must be {choices}, got {given:?}")));
            };
            Value::Choice(chosen)
        }
    })
}

/// `base` with the positional `args` (in table order) and keywords `kwargs` set, checked.
pub fn with<T: Table>(
    class: &str,
    mut base: T,
    args: &Bound<'_, PyTuple>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<T> {
    let fields = T::fields();
    if args.len() > fields.len() {
        return Err(type_error(format!(
            "{class}() takes at most {} positional arguments ({}), got {}",
            fields.len(),
            names(fields),
            args.len()
        )));
    }
    let mut given = vec![false; fields.len()];
    for (i, (field, obj)) in fields.iter().zip(args.iter()).enumerate() {
        set(&mut base, field, &obj)?;
        given[i] = true;
    }
    for (key, obj) in kwargs.into_iter().flatten() {
        let key: String = key.extract()?;
        let Some(i) = fields.iter().position(|f| f.name == key) else {
            return Err(type_error(format!(
                "{class}() got an unexpected keyword argument '{key}'; its fields are {}",
                names(fields)
            )));
        };
        if given[i] {
            return Err(type_error(format!(
                "{class}() got multiple values for argument '{key}'"
            )));
        }
        given[i] = true;
        set(&mut base, &fields[i], &obj)?;
    }
    base.validate()?;
    Ok(base)
}

/// Sets `field` of `table` from a Python object, the error naming the field.
pub fn set<T: Table>(table: &mut T, field: &Field, obj: &Bound<'_, PyAny>) -> PyResult<()> {
    let value = from_py(obj, field)?;
    table.set(field.name, value).expect("a value of the field's own kind");
    Ok(())
}

fn names(fields: &[Field]) -> String {
    fields.iter().map(|f| f.name).collect::<Vec<_>>().join(", ")
}

/// The table's values as a dict, `{name: value}` in table order.
pub fn as_dict<'py, T: Table>(py: Python<'py>, table: &T) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (field, value) in table.values() {
        d.set_item(field.name, to_py(py, value)?)?;
    }
    Ok(d)
}

/// `Class(name=value, …)` with every field, each value as Python writes it.
pub fn repr<T: Table>(py: Python<'_>, class: &str, table: &T) -> PyResult<String> {
    repr_with(py, class, table, &[])
}

/// [`repr`] with the class's own keywords after the fields (`threads=4`), each value a
/// Python object.
pub fn repr_with<T: Table>(
    py: Python<'_>,
    class: &str,
    table: &T,
    extra: &[(&str, Bound<'_, PyAny>)],
) -> PyResult<String> {
    let mut parts = Vec::new();
    for (field, value) in table.values() {
        parts.push(format!("{}={}", field.name, to_py(py, value)?.repr()?));
    }
    for (name, value) in extra {
        parts.push(format!("{name}={}", value.repr()?));
    }
    Ok(format!("{class}({})", parts.join(", ")))
}

/// A hash of every value's bits (FNV-1a), consistent with equality for the values a
/// table holds (no NaN passes a check).
pub fn hash<T: Table>(table: &T) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut mix = |bits: u64| h = (h ^ bits).wrapping_mul(0x0100_0000_01b3);
    for (_, value) in table.values() {
        match value {
            // 0.0 and -0.0 are equal, so they must hash alike
            Value::Real(v) => mix((v + 0.0).to_bits()),
            Value::MaybeReal(None) => mix(u64::MAX),
            Value::MaybeReal(Some(v)) => mix((v + 0.0).to_bits()),
            Value::Count(n) => mix(n as u64),
            Value::Flag(b) => mix(b as u64),
            Value::Range([lo, hi]) => {
                mix((lo + 0.0).to_bits());
                mix((hi + 0.0).to_bits())
            }
            Value::Seed(s) => mix(s),
            Value::Choice(name) => name.bytes().for_each(|b| mix(b as u64)),
        }
    }
    h
}

/// `(type(obj), (values…))`: unpickles through the constructor, positionally in
/// table order, so pickles of fewer fields (older releases) still load.
pub fn reduce<'py, P: FieldClass>(slf: &Bound<'py, P>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
    let py = slf.py();
    let values = slf
        .get()
        .core()
        .values()
        .into_iter()
        .map(|(_, v)| to_py(py, v))
        .collect::<PyResult<Vec<_>>>()?;
    Ok((slf.as_any().get_type().into_any(), PyTuple::new(py, values)?))
}

/// Equal when `other` is of the same class (or a subclass) with equal fields.
pub fn eq<P: FieldClass>(me: &P, other: &Bound<'_, PyAny>) -> bool {
    other.cast::<P>().is_ok_and(|o| o.get().core() == me.core())
}

/// A copy of `slf` with the fields named in `changes` replaced, of the same Python
/// class (a subclass stays one).
pub fn replace<'py, P: FieldClass>(
    slf: &Bound<'py, P>,
    changes: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let py = slf.py();
    let core = with(P::PY_NAME, *slf.get().core(), &PyTuple::empty(py), changes)?;
    let kwargs = as_dict(py, &core)?;
    slf.as_any().get_type().call((), Some(&kwargs))
}

/// One table as data: a list of `{name, kind, default, min, max, doc, search}`.
pub fn table<'py, T: Table>(py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for (field, default) in T::default().values() {
        let d = PyDict::new(py);
        d.set_item("name", field.name)?;
        d.set_item("kind", field.kind.python())?;
        d.set_item("default", to_py(py, default)?)?;
        let (min, max) = field.check.bounds().unzip();
        d.set_item("min", min)?;
        d.set_item("max", max)?;
        d.set_item("error_name", field.error_name)?;
        d.set_item("doc", field.doc.lines().map(str::trim).collect::<Vec<_>>().join(" "))?;
        d.set_item("search", field.search.map(|s| (s.lo, s.hi, s.log)))?;
        out.append(d)?;
    }
    Ok(out)
}

/// Adds class `P` to `m` with one read-only property per field (its doc the field's)
/// and an `inspect` signature listing the fields with their defaults.
pub fn add_class<P: FieldClass>(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<P>()?;
    let cls = py.get_type::<P>();
    add_properties::<P::Core>(&cls, |obj| Ok(*obj.cast::<P>()?.get().core()))?;
    cls.setattr("__signature__", signature::<P::Core>(py)?)?;
    Ok(())
}

/// One read-only property per field of `T` on `cls`, its doc the field's, reading the
/// table that `table` finds in an instance.
pub fn add_properties<T: Table>(cls: &Bound<'_, PyType>, table: fn(&Bound<'_, PyAny>) -> PyResult<T>) -> PyResult<()> {
    let py = cls.py();
    let property = py.import("builtins")?.getattr("property")?;
    for field in T::fields() {
        let name = field.name;
        let get = PyCFunction::new_closure(py, None, None, move |args: &Bound<'_, PyTuple>, _kwargs| {
            let obj = args.get_item(0)?;
            let value = table(&obj)?.get(name).expect("a declared field");
            to_py(obj.py(), value).map(Bound::unbind)
        })?;
        let doc = field.doc.lines().map(str::trim).collect::<Vec<_>>().join(" ");
        cls.setattr(name, property.call1((get, py.None(), py.None(), doc))?)?;
    }
    Ok(())
}

/// `(b=None, capacity=1.0, …)` as an `inspect.Signature`, so `help()` and stubtest see
/// the table's keywords and defaults.
fn signature<T: Table>(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    signature_with::<T>(py, "POSITIONAL_OR_KEYWORD", &[])
}

/// The table's fields with their defaults, of parameter kind `kind` ("KEYWORD_ONLY"…),
/// then the class's own keywords `extra` with theirs, as an `inspect.Signature`.
pub fn signature_with<'py, T: Table>(
    py: Python<'py>,
    kind: &str,
    extra: &[(&str, Bound<'py, PyAny>)],
) -> PyResult<Bound<'py, PyAny>> {
    let inspect = py.import("inspect")?;
    let parameter = inspect.getattr("Parameter")?;
    let kind = parameter.getattr(kind)?;
    let mut params = Vec::new();
    let mut all = Vec::new();
    for (field, default) in T::default().values() {
        all.push((field.name, to_py(py, default)?));
    }
    all.extend(extra.iter().map(|(n, v)| (*n, v.clone())));
    for (name, default) in all {
        let kw = PyDict::new(py);
        kw.set_item("default", default)?;
        params.push(parameter.call((name, &kind), Some(&kw))?);
    }
    inspect.getattr("Signature")?.call1((params,))
}

/// The methods every field class (a frozen pyclass with the table in `inner`) has,
/// written once: `#[new]` from the table's keywords, `as_dict`, `replace`, `__eq__`,
/// `__hash__`, `__reduce__`, `__repr__`; `$extra` are the class's own methods.
macro_rules! field_methods {
    ($class:ident($core:ty) as $py_name:literal { $($extra:tt)* }) => {
        impl $crate::python::fields::FieldClass for $class {
            type Core = $core;
            const PY_NAME: &'static str = $py_name;
            fn core(&self) -> &$core {
                &self.inner
            }
            fn wrap(inner: $core) -> Self {
                Self { inner }
            }
        }

        #[pymethods]
        impl $class {
            #[new]
            #[pyo3(signature = (*args, **kwargs))]
            fn new(args: &Bound<'_, pyo3::types::PyTuple>, kwargs: Option<&Bound<'_, pyo3::types::PyDict>>) -> PyResult<Self> {
                use $crate::python::fields::FieldClass;
                let core = $crate::python::fields::with(Self::PY_NAME, Default::default(), args, kwargs)?;
                Ok(Self::wrap(core))
            }

            /// The fields as a dict (``Class(**d)`` makes it again).
            fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
                use $crate::python::fields::FieldClass;
                $crate::python::fields::as_dict(py, self.core())
            }

            /// A copy with the fields named replaced, checked as the constructor does.
            #[pyo3(signature = (**changes))]
            fn replace<'py>(slf: &Bound<'py, Self>, changes: Option<&Bound<'py, pyo3::types::PyDict>>) -> PyResult<Bound<'py, PyAny>> {
                $crate::python::fields::replace(slf, changes)
            }

            fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
                $crate::python::fields::eq(self, other)
            }

            fn __hash__(&self) -> u64 {
                use $crate::python::fields::FieldClass;
                $crate::python::fields::hash(self.core())
            }

            fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, pyo3::types::PyTuple>)> {
                $crate::python::fields::reduce(slf)
            }

            fn __repr__(slf: &Bound<'_, Self>) -> PyResult<String> {
                use $crate::python::fields::FieldClass;
                let class = slf.as_any().get_type().name()?.to_string();
                $crate::python::fields::repr(slf.py(), &class, slf.get().core())
            }

            $($extra)*
        }
    };
}
pub(crate) use field_methods;

//! Variables declared once. A [`Param`] row names a physical parameter, its type, unit, bounds
//! and description, and the field of the model's parameter struct it reads and writes; a [`Var`]
//! row declares any other variable (its names, kind, unit, start, bounds, description). The value
//! references ([`offset`], [`var_offset`], at compile time), the reader ([`read()`]), the writer
//! ([`write()`]) and the rows of the variable table ([`crate::sim::TableBuilder::parameters`],
//! [`crate::sim::TableBuilder::variables`]) all derive from these lists, so they cannot disagree.
//!
//! ```
//! use fmu_core::declare::{offset, read, Param};
//! use fmu_core::real;
//!
//! #[derive(Debug, Default, PartialEq)]
//! struct P {
//!     g: f64,
//!     k: [f64; 2],
//! }
//! const PARAMS: [Param<P>; 2] = [
//!     real!("g", g, "m/s2", Some(0.0), "gravitational acceleration"),
//!     real!("k", [2] k, "N/m", Some(0.0), "stiffness, spring {i}"),
//! ];
//! const K: usize = offset(&PARAMS, "k");
//! assert_eq!(K, 1);
//! // A name the table does not declare is refused at compile time (see the next example).
//! let p = read(&PARAMS, &[9.81, 1.0, 2.0], 0);
//! assert_eq!(p, P { g: 9.81, k: [1.0, 2.0] });
//! ```

//!
//! ```compile_fail
//! use fmu_core::declare::{offset, Param};
//! use fmu_core::real;
//! #[derive(Default)]
//! struct P {
//!     g: f64,
//! }
//! const PARAMS: [Param<P>; 1] = [real!("g", g, "m/s2", None, "gravity")];
//! const MISSPELT: usize = offset(&PARAMS, "gg");
//! let _ = MISSPELT;
//! ```
use crate::model::SolverVrs;
use crate::sim::{StateLayout, VarType};

/// One parameter, or an array of `len` parameters named `name[1]` .. `name[len]`, of the
/// parameter struct `P`.
pub struct Param<P> {
    /// FMU name (without the index of an array).
    pub name: &'static str,
    /// Elements: 1 for a scalar (named `name`), more for an array (named `name[i]`).
    pub len: usize,
    /// Base type.
    pub ty: VarType,
    /// Unit ("" for none).
    pub unit: &'static str,
    /// Inclusive lower bound.
    pub min: Option<f64>,
    /// Inclusive upper bound.
    pub max: Option<f64>,
    /// Description; in an array, `{i}` stands for the 1-based index and `{label}` for the
    /// element's entry of the model's labels (see [`crate::sim::TableBuilder::parameters`]).
    pub description: &'static str,
    /// Element `i` of the field, as the value array stores it.
    pub get: fn(&P, usize) -> f64,
    /// Sets element `i` of the field from the value array.
    pub set: fn(&mut P, usize, f64),
    /// What `{label}` stands for in the description of each element (empty: none).
    pub labels: &'static [&'static str],
}

/// A Real parameter: `real!("name", field.path, unit, min, description)` for a scalar field,
/// `real!("name", [N] field.path, unit, min, description, labels)` for an array field of N
/// elements whose description names each element's label (`{label}`) or index (`{i}`).
#[macro_export]
macro_rules! real {
    ($name:literal, [$n:literal] $($field:ident).+, $unit:literal, $min:expr, $desc:literal) => {
        $crate::real!($name, [$n] $($field).+, $unit, $min, $desc, &[])
    };
    ($name:literal, [$n:literal] $($field:ident).+, $unit:literal, $min:expr, $desc:literal, $labels:expr) => {
        $crate::declare::Param {
            name: $name,
            len: $n,
            ty: $crate::sim::VarType::Real,
            unit: $unit,
            min: $min,
            max: None,
            description: $desc,
            get: |p, i| p.$($field).+[i],
            set: |p, i, v| p.$($field).+[i] = v,
            labels: $labels,
        }
    };
    ($name:literal, $($field:ident).+, $unit:literal, $min:expr, $desc:literal) => {
        $crate::declare::Param {
            name: $name,
            len: 1,
            ty: $crate::sim::VarType::Real,
            unit: $unit,
            min: $min,
            max: None,
            description: $desc,
            get: |p, _| p.$($field).+,
            set: |p, _, v| p.$($field).+ = v,
            labels: &[],
        }
    };
}

/// How the elements of a declared variable are named.
#[derive(Debug, Clone, Copy)]
pub enum Names {
    /// `name` itself (one element).
    One,
    /// `name[1]` .. `name[len]`.
    Indexed,
    /// These names, one per element (the row's `name` is the first).
    List(&'static [&'static str]),
}

/// What a declared variable is (the parameters of the model's parameter struct are
/// [`Param`] rows instead).
#[derive(Debug, Clone, Copy)]
pub enum Kind {
    /// A parameter outside the parameter struct (a switch of initialization, say).
    Parameter,
    /// An input.
    Input,
    /// An integrated state.
    State {
        /// The variable this one is the time derivative of, element by element.
        derivative_of: Option<&'static str>,
        /// For a state that initialization may replace: the value references its value after
        /// initialization depends on, for element i. None: the start value is kept.
        approx: Option<fn(usize) -> Vec<u32>>,
    },
    /// A calculated output.
    Output {
        /// The variable this one is the time derivative of, element by element.
        derivative_of: Option<&'static str>,
        /// The variables (every element of each) it depends on directly, in this order.
        depends_on: &'static [&'static str],
    },
}

impl Kind {
    /// A state whose start value initialization keeps, the time derivative of `derivative_of`
    /// (element by element) or of nothing.
    pub const fn state(derivative_of: Option<&'static str>) -> Self {
        Kind::State {
            derivative_of,
            approx: None,
        }
    }

    /// An output depending directly on `depends_on`, the time derivative of nothing.
    pub const fn output(depends_on: &'static [&'static str]) -> Self {
        Kind::Output {
            derivative_of: None,
            depends_on,
        }
    }
}

/// One variable, or an array of `len`, declared once: everything the variable table, the value
/// references and modelDescription.xml need.
#[derive(Debug, Clone, Copy)]
pub struct Var {
    /// FMU name (of the first element for [`Names::List`]).
    pub name: &'static str,
    /// How the elements are named.
    pub names: Names,
    /// Elements.
    pub len: usize,
    /// Base type.
    pub ty: VarType,
    /// What it is.
    pub kind: Kind,
    /// Unit ("" for none).
    pub unit: &'static str,
    /// Start value of every element, unless the model computes one (see
    /// [`crate::sim::TableBuilder::variables`]).
    pub start: f64,
    /// Inclusive lower bound.
    pub min: Option<f64>,
    /// Inclusive upper bound.
    pub max: Option<f64>,
    /// Typical magnitude of a state (FMI's `nominal`; None for 1).
    pub nominal: Option<f64>,
    /// Description, with `{i}` and `{label}` as for [`Param::description`].
    pub description: &'static str,
    /// What `{label}` stands for, per element.
    pub labels: &'static [&'static str],
}

impl Var {
    /// A Real variable with no bounds, start value 0 and no labels, named as `names` says.
    pub const fn real(
        name: &'static str,
        names: Names,
        len: usize,
        kind: Kind,
        unit: &'static str,
        description: &'static str,
    ) -> Self {
        Var {
            name,
            names,
            len,
            ty: VarType::Real,
            kind,
            unit,
            start: 0.0,
            min: None,
            max: None,
            nominal: None,
            description,
            labels: &[],
        }
    }

    /// The same variable with nominal value `nominal` (a state's typical magnitude).
    pub const fn nominal(self, nominal: f64) -> Self {
        Var {
            nominal: Some(nominal),
            ..self
        }
    }

    /// The same variable with `{label}` standing for `labels`.
    pub const fn labelled(self, labels: &'static [&'static str]) -> Self {
        Var { labels, ..self }
    }

    /// The same variable with lower bound `min`.
    pub const fn min(self, min: f64) -> Self {
        Var {
            min: Some(min),
            ..self
        }
    }

    /// The same variable with start value `start`.
    pub const fn start(self, start: f64) -> Self {
        Var { start, ..self }
    }

    /// The same variable with base type `ty`.
    pub const fn of_type(self, ty: VarType) -> Self {
        Var { ty, ..self }
    }

    /// The FMU name of element `i`.
    pub fn element_name(&self, i: usize) -> String {
        match self.names {
            Names::One => self.name.to_owned(),
            Names::Indexed => format!("{}[{}]", self.name, i + 1),
            Names::List(list) => list[i].to_owned(),
        }
    }
}

/// The position of `name` (a row's name, or an element of a [`Names::List`]) in `vars`,
/// counting every element. Evaluated at compile time where used in a constant.
pub const fn var_offset(vars: &[Var], name: &str) -> usize {
    let mut i = 0;
    let mut at = 0;
    while i < vars.len() {
        match vars[i].names {
            // A listed name is one element, also the first.
            Names::List(list) => {
                let mut j = 0;
                while j < list.len() {
                    if str_eq(list[j], name) {
                        return at + j;
                    }
                    j += 1;
                }
            }
            _ => {
                if str_eq(vars[i].name, name) {
                    return at;
                }
            }
        }
        at += vars[i].len;
        i += 1;
    }
    panic!("no variable of that name in the table")
}

/// The number of values `vars` declares. Refuses (at compile time, where used in a constant) a
/// [`Names::List`] whose length is not the row's, or whose first name is not the row's.
pub const fn var_count(vars: &[Var]) -> usize {
    let mut i = 0;
    let mut n = 0;
    while i < vars.len() {
        if let Names::List(list) = vars[i].names {
            assert!(
                list.len() == vars[i].len && str_eq(list[0], vars[i].name),
                "a Names::List must name every element, the first as the row"
            );
        } else if let Names::One = vars[i].names {
            assert!(vars[i].len == 1, "Names::One is for one element");
        }
        n += vars[i].len;
        i += 1;
    }
    n
}

/// The value references of the solver settings in a model's table, which is laid out in three
/// parts: the physical parameters `params`, the solver settings, the other variables
/// ([`crate::sim::TableBuilder::model_table`] builds it so).
pub const fn solver_vrs<P>(params: &[Param<P>]) -> SolverVrs {
    SolverVrs::from_first(count(params))
}

/// The value reference of the variable `name` of `vars` in a model's table laid out as
/// [`solver_vrs`] says. Evaluated at compile time where used in a constant.
pub const fn var_vr<P>(params: &[Param<P>], vars: &[Var], name: &str) -> u32 {
    (count(params) + SolverVrs::COUNT + var_offset(vars, name)) as u32
}

/// The number of variables of a model's table laid out as [`solver_vrs`] says.
pub const fn table_len<P>(params: &[Param<P>], vars: &[Var]) -> u32 {
    (count(params) + SolverVrs::COUNT + var_count(vars)) as u32
}

/// The nominal value of each integrated state x = (q, q̇, W_in, W_diss, …) of a model's table laid
/// out as [`solver_vrs`] says, in the order of x: the `nominal` its declaration gives (1 where it
/// gives none). The adaptive integrator scales its absolute tolerance by these, and
/// modelDescription.xml declares the same numbers, so both come from the one declaration.
/// Evaluated at compile time where used in a constant; a state outside `vars` does not compile.
pub const fn state_nominals<P, const NX: usize>(
    params: &[Param<P>],
    vars: &[Var],
    states: StateLayout,
) -> [f64; NX] {
    let first = count(params) + SolverVrs::COUNT;
    let mut out = [1.0; NX];
    let mut s = 0;
    while s < NX {
        let vr = states.vr(NX, s);
        assert!(vr >= first, "a state must be a variable, not a parameter");
        let mut i = 0;
        let mut at = first;
        loop {
            assert!(i < vars.len(), "no variable at the state's value reference");
            if vr < at + vars[i].len {
                if let Some(n) = vars[i].nominal {
                    out[s] = n;
                }
                break;
            }
            at += vars[i].len;
            i += 1;
        }
        s += 1;
    }
    out
}

/// The position of the parameter (or the first element of the array) `name` in `table`,
/// counting every element: its value reference when the table starts at 0. Evaluated at
/// compile time where used in a constant; a name not in the table does not compile there.
pub const fn offset<P>(table: &[Param<P>], name: &str) -> usize {
    let mut i = 0;
    let mut at = 0;
    while i < table.len() {
        if str_eq(table[i].name, name) {
            return at;
        }
        at += table[i].len;
        i += 1;
    }
    panic!("no parameter of that name in the table")
}

/// The number of values `table` declares (arrays counted by element).
pub const fn count<P>(table: &[Param<P>]) -> usize {
    let mut i = 0;
    let mut n = 0;
    while i < table.len() {
        n += table[i].len;
        i += 1;
    }
    n
}

const fn str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// The parameters in `values` from value reference `first` on, into a default `P` (every field
/// the table names is read).
pub fn read<P: Default>(table: &[Param<P>], values: &[f64], first: usize) -> P {
    let mut p = P::default();
    let mut k = first;
    for row in table {
        for i in 0..row.len {
            (row.set)(&mut p, i, values[k]);
            k += 1;
        }
    }
    p
}

/// Writes the parameters of `p` into `values` from value reference `first` on.
pub fn write<P>(table: &[Param<P>], p: &P, values: &mut [f64], first: usize) {
    let mut k = first;
    for row in table {
        for i in 0..row.len {
            values[k] = (row.get)(p, i);
            k += 1;
        }
    }
}

/// The description of element `i` (0-based) of `row`, its `{i}` and `{label}` filled in.
pub fn element_description<P>(row: &Param<P>, i: usize) -> String {
    fill(row.description, row.labels, i)
}

/// `description` with `{i}` replaced by `i + 1` and `{label}` by `labels[i]` (empty when
/// there is none).
pub fn fill(description: &str, labels: &[&str], i: usize) -> String {
    use std::fmt::Write;
    let label = labels.get(i).copied().unwrap_or("");
    // One pass into one allocation: fmi2Instantiate builds the table, so this runs once per
    // element per instance.
    let mut out = String::with_capacity(description.len() + label.len());
    let mut rest = description;
    while let Some(k) = rest.find('{') {
        out.push_str(&rest[..k]);
        let tail = &rest[k..];
        if let Some(after) = tail.strip_prefix("{i}") {
            let _ = write!(out, "{}", i + 1);
            rest = after;
        } else if let Some(after) = tail.strip_prefix("{label}") {
            out.push_str(label);
            rest = after;
        } else {
            out.push('{');
            rest = &tail[1..];
        }
    }
    out.push_str(rest);
    out
}

/// The FMU name of element `i` (0-based) of `row`.
pub fn element_name<P>(row: &Param<P>, i: usize) -> String {
    if row.len == 1 {
        row.name.to_owned()
    } else {
        format!("{}[{}]", row.name, i + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Default, Clone, PartialEq)]
    struct Inner {
        c: f64,
    }
    #[derive(Debug, Default, Clone, PartialEq)]
    struct P {
        a: f64,
        b: [f64; 3],
        inner: Inner,
        flag: bool,
    }
    const TABLE: [Param<P>; 4] = [
        real!("a", a, "m", Some(0.0), "a"),
        real!("b", [3] b, "m", None, "b {i}"),
        real!("inner_c", inner.c, "", None, "c"),
        Param {
            name: "flag",
            len: 1,
            ty: VarType::Boolean,
            unit: "",
            min: None,
            max: None,
            description: "a flag",
            get: |p, _| if p.flag { 1.0 } else { 0.0 },
            set: |p, _, v| p.flag = v != 0.0,
            labels: &[],
        },
    ];

    #[test]
    fn offsets_count_elements_and_reading_inverts_writing() {
        const C: usize = offset(&TABLE, "inner_c");
        assert_eq!((offset(&TABLE, "a"), offset(&TABLE, "b"), C), (0, 1, 4));
        assert_eq!(offset(&TABLE, "flag"), 5);
        assert_eq!(count(&TABLE), 6);
        let p = P {
            a: 1.0,
            b: [2.0, 3.0, 4.0],
            inner: Inner { c: 5.0 },
            flag: true,
        };
        let mut v = vec![-1.0; 8];
        write(&TABLE, &p, &mut v, 2);
        assert_eq!(v, [-1.0, -1.0, 1.0, 2.0, 3.0, 4.0, 5.0, 1.0]);
        assert_eq!(read(&TABLE, &v, 2), p);
        assert_eq!(element_name(&TABLE[1], 2), "b[3]");
        assert_eq!(element_description(&TABLE[1], 2), "b 3");
        let labelled: Param<P> =
            real!("b", [3] b, "m", None, "{x} b {i}: {label}{", &["p", "q", "r"]);
        assert_eq!(element_description(&labelled, 1), "{x} b 2: q{");
        assert_eq!(element_name(&TABLE[0], 0), "a");
    }

    #[test]
    #[should_panic(expected = "no parameter")]
    fn an_unknown_name_is_refused() {
        offset(&TABLE, "nope");
    }
}

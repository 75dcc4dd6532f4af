//! The single statement of a model's variables.
//!
//! A model returns a `Vec<Variable>` from [`crate::FmuModel::variables`]; everything else
//! (value references, modelDescription.xml, GUID, the get/set checks) is derived from it.

use std::fmt;

/// Base type of a scalar variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    String,
}

impl VarType {
    pub fn xml_name(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
        }
    }
}

/// FMI 2.0 `causality`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
}

impl Causality {
    pub fn xml_name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
        }
    }
}

/// FMI 2.0 `variability`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

impl Variability {
    pub fn xml_name(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// FMI 2.0 `initial`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

impl Initial {
    pub fn xml_name(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Approx => "approx",
            Initial::Calculated => "calculated",
        }
    }
}

/// A typed value (start values, values in snapshots).
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl Value {
    pub fn var_type(&self) -> VarType {
        match self {
            Value::Real(_) => VarType::Real,
            Value::Integer(_) => VarType::Integer,
            Value::Boolean(_) => VarType::Boolean,
            Value::String(_) => VarType::String,
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Real(v) => write!(f, "{v}"),
            Value::Integer(v) => write!(f, "{v}"),
            Value::Boolean(v) => write!(f, "{v}"),
            Value::String(v) => write!(f, "{v:?}"),
        }
    }
}

/// One scalar variable, as declared by the model author.
///
/// Build it with the constructors ([`Variable::parameter`], [`Variable::input`],
/// [`Variable::output`], [`Variable::new`], ...) and the chained setters. All combination
/// rules of the FMI 2.0 spec (causality x variability x initial, start required/forbidden,
/// dependencies only on outputs, ...) are checked when the model description is built,
/// with a message naming the variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    pub name: String,
    pub var_type: VarType,
    pub causality: Causality,
    pub variability: Variability,
    /// `None`: attribute omitted; the spec's default for the causality/variability applies.
    pub initial: Option<Initial>,
    pub start: Option<Value>,
    pub unit: Option<String>,
    pub display_unit: Option<String>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub nominal: Option<f64>,
    pub description: Option<String>,
    /// Outputs only: names of the inputs (or the independent variable) this output depends on
    /// *directly* at a communication point. `Some(vec![])` = no direct feedthrough.
    /// Outputs must state it (`None` on an output is rejected, so nobody forgets).
    pub dependencies: Option<Vec<String>>,
}

impl Variable {
    /// General constructor. Prefer the shorthands below.
    pub fn new(
        name: impl Into<String>,
        var_type: VarType,
        causality: Causality,
        variability: Variability,
    ) -> Self {
        Variable {
            name: name.into(),
            var_type,
            causality,
            variability,
            initial: None,
            start: None,
            unit: None,
            display_unit: None,
            min: None,
            max: None,
            nominal: None,
            description: None,
            dependencies: None,
        }
    }

    /// Real parameter, variability fixed, with its value.
    pub fn parameter(name: impl Into<String>, start: f64) -> Self {
        Self::new(
            name,
            VarType::Real,
            Causality::Parameter,
            Variability::Fixed,
        )
        .start(start)
    }

    /// Real parameter that may be changed at communication points.
    pub fn tunable_parameter(name: impl Into<String>, start: f64) -> Self {
        Self::new(
            name,
            VarType::Real,
            Causality::Parameter,
            Variability::Tunable,
        )
        .start(start)
    }

    /// Continuous Real input with its default value (used when the host never sets it).
    pub fn input(name: impl Into<String>, start: f64) -> Self {
        Self::new(
            name,
            VarType::Real,
            Causality::Input,
            Variability::Continuous,
        )
        .start(start)
    }

    /// Continuous Real output, initial="calculated" (computed in exit_initialization).
    /// Remember `.depends_on(..)`.
    pub fn output(name: impl Into<String>) -> Self {
        Self::new(
            name,
            VarType::Real,
            Causality::Output,
            Variability::Continuous,
        )
    }

    /// Continuous Real local variable (not connectable), initial="calculated".
    pub fn local(name: impl Into<String>) -> Self {
        Self::new(
            name,
            VarType::Real,
            Causality::Local,
            Variability::Continuous,
        )
    }

    /// Real calculated parameter (computed during initialization).
    pub fn calculated_parameter(name: impl Into<String>) -> Self {
        Self::new(
            name,
            VarType::Real,
            Causality::CalculatedParameter,
            Variability::Fixed,
        )
    }

    /// The independent variable (time, unit "s"). Optional; the layer keeps its value.
    pub fn time(name: impl Into<String>) -> Self {
        Self::new(
            name,
            VarType::Real,
            Causality::Independent,
            Variability::Continuous,
        )
        .unit("s")
    }

    /// Change the base type (e.g. `Variable::parameter("n", 0.0).typed(VarType::Integer)`
    /// is awkward; use `.start_int(..)` etc., which set the type too).
    pub fn typed(mut self, t: VarType) -> Self {
        self.var_type = t;
        self
    }
    pub fn causality(mut self, c: Causality) -> Self {
        self.causality = c;
        self
    }
    pub fn variability(mut self, v: Variability) -> Self {
        self.variability = v;
        self
    }
    pub fn initial(mut self, i: Initial) -> Self {
        self.initial = Some(i);
        self
    }
    /// Real start value.
    pub fn start(mut self, v: f64) -> Self {
        self.start = Some(Value::Real(v));
        self
    }
    /// Integer start value (also makes the variable an Integer; discrete unless it is a parameter).
    pub fn start_int(mut self, v: i32) -> Self {
        self.var_type = VarType::Integer;
        self.start = Some(Value::Integer(v));
        self.fix_non_real_variability();
        self
    }
    /// Boolean start value (also makes the variable a Boolean).
    pub fn start_bool(mut self, v: bool) -> Self {
        self.var_type = VarType::Boolean;
        self.start = Some(Value::Boolean(v));
        self.fix_non_real_variability();
        self
    }
    /// String start value (also makes the variable a String).
    pub fn start_str(mut self, v: impl Into<String>) -> Self {
        self.var_type = VarType::String;
        self.start = Some(Value::String(v.into()));
        self.fix_non_real_variability();
        self
    }
    fn fix_non_real_variability(&mut self) {
        if self.variability == Variability::Continuous {
            self.variability = Variability::Discrete;
        }
    }
    pub fn unit(mut self, u: impl Into<String>) -> Self {
        self.unit = Some(u.into());
        self
    }
    pub fn display_unit(mut self, u: impl Into<String>) -> Self {
        self.display_unit = Some(u.into());
        self
    }
    pub fn min(mut self, v: f64) -> Self {
        self.min = Some(v);
        self
    }
    pub fn max(mut self, v: f64) -> Self {
        self.max = Some(v);
        self
    }
    pub fn range(self, lo: f64, hi: f64) -> Self {
        self.min(lo).max(hi)
    }
    pub fn nominal(mut self, v: f64) -> Self {
        self.nominal = Some(v);
        self
    }
    pub fn description(mut self, d: impl Into<String>) -> Self {
        self.description = Some(d.into());
        self
    }
    /// Direct feedthrough: the inputs this output depends on at a communication point.
    pub fn depends_on<S: AsRef<str>>(mut self, inputs: &[S]) -> Self {
        self.dependencies = Some(inputs.iter().map(|s| s.as_ref().to_string()).collect());
        self
    }
}

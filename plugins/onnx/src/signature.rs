//! What a model must take and give: tensor specs, a signature, and the comparison with what a loaded model
//! declares.

use super::*;

/// One expected input or output: name, element type, shape (`None` = dynamic dimension).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TensorSpec {
    pub name: String,
    pub ty: ElementType,
    pub shape: Vec<Option<usize>>,
}

impl TensorSpec {
    pub fn new(name: impl Into<String>, ty: ElementType, shape: &[Option<usize>]) -> Self {
        TensorSpec {
            name: name.into(),
            ty,
            shape: shape.to_vec(),
        }
    }

    /// An `f32` tensor, the common case.
    pub fn f32(name: impl Into<String>, shape: &[Option<usize>]) -> Self {
        Self::new(name, ElementType::Float32, shape)
    }

    pub(crate) fn shape_matches(&self, actual: &[usize]) -> bool {
        actual.len() == self.shape.len()
            && self
                .shape
                .iter()
                .zip(actual)
                .all(|(want, &got)| want.is_none_or(|w| w == got))
    }

    pub(crate) fn shape_string(&self) -> String {
        let dims: Vec<String> = self
            .shape
            .iter()
            .map(|d| d.map_or_else(|| "?".to_string(), |n| n.to_string()))
            .collect();
        format!("[{}]", dims.join(", "))
    }
}

impl fmt::Display for TensorSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}{}", self.name, self.ty, self.shape_string())
    }
}

/// The inputs and outputs a plugin expects its model to have, plus how to get such a model.
///
/// Matching is by name and exact: the model must have these inputs and outputs and no others,
/// with the same element types and ranks. A fixed expected dimension needs the same fixed
/// dimension or a dynamic one in the model; a dynamic (`None`) one needs a dynamic one, since
/// the plugin will feed varying sizes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Signature {
    pub inputs: Vec<TensorSpec>,
    pub outputs: Vec<TensorSpec>,
    /// Shown when the model file is missing, e.g. "run `scripts/fetch_models.py`".
    pub hint: String,
}

impl Signature {
    pub fn new(hint: impl Into<String>) -> Self {
        Signature {
            inputs: Vec::new(),
            outputs: Vec::new(),
            hint: hint.into(),
        }
    }

    #[must_use]
    pub fn input(mut self, spec: TensorSpec) -> Self {
        self.inputs.push(spec);
        self
    }

    #[must_use]
    pub fn output(mut self, spec: TensorSpec) -> Self {
        self.outputs.push(spec);
        self
    }

    fn io_string(inputs: &[TensorSpec], outputs: &[TensorSpec]) -> String {
        let list = |specs: &[TensorSpec]| {
            specs
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        };
        format!("({}) -> ({})", list(inputs), list(outputs))
    }

    pub(crate) fn inputs_string(&self) -> String {
        self.inputs
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl fmt::Display for Signature {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&Self::io_string(&self.inputs, &self.outputs))
    }
}

/// What the model itself declares for one input/output.
#[derive(Debug, Clone)]
pub(crate) struct ModelSpec {
    pub(crate) name: String,
    /// `None` for sequences, maps and optionals, which a [`Signature`] cannot express.
    pub(crate) tensor: Option<(ElementType, Vec<Option<usize>>)>,
    pub(crate) display: String,
}

impl ModelSpec {
    pub(crate) fn from_outlet(name: &str, dtype: &ValueType) -> Self {
        let (tensor, display) = match dtype {
            ValueType::Tensor { ty, shape, .. } => {
                // ORT marks dynamic (and symbolic) dimensions with -1.
                let dims: Vec<Option<usize>> =
                    shape.iter().map(|&d| usize::try_from(d).ok()).collect();
                let spec = TensorSpec::new(name, *ty, &dims);
                (Some((*ty, dims)), spec.to_string())
            }
            other => (None, format!("{name}: {other}")),
        };
        ModelSpec {
            name: name.to_string(),
            tensor,
            display,
        }
    }
}

/// First difference between what is expected and what the model declares, for one side.
pub(crate) fn compare(kind: &str, expected: &[TensorSpec], actual: &[ModelSpec]) -> Option<String> {
    for want in expected {
        let Some(got) = actual.iter().find(|a| a.name == want.name) else {
            return Some(format!("{kind} `{}` is missing from the model", want.name));
        };
        let ok = match &got.tensor {
            Some((ty, dims)) => {
                *ty == want.ty
                    && dims.len() == want.shape.len()
                    && want.shape.iter().zip(dims).all(|(w, g)| match (w, g) {
                        (Some(w), Some(g)) => w == g,
                        (Some(_), None) => true,
                        (None, g) => g.is_none(),
                    })
            }
            None => false,
        };
        if !ok {
            return Some(format!(
                "{kind} `{}`: expected {want}, model has {}",
                want.name, got.display
            ));
        }
    }
    actual
        .iter()
        .find(|a| !expected.iter().any(|w| w.name == a.name))
        .map(|extra| format!("model has an unexpected {kind} `{}`", extra.display))
}

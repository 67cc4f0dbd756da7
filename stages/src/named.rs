//! Choices a user makes by name (the estimator, the sampler, the BVH layout, the pipeline):
//! each lists its values once, with their command-line spellings, and is parsed from them
//! here, so that the list is written once and the error names every accepted spelling.

/// A choice of a few values, each with a name.
pub trait Named: Copy + Send + Sync + 'static {
    /// What the values are, for errors: "estimator", "sampler", ….
    const WHAT: &'static str;
    /// Every value, in the order the command line lists them.
    const ALL: &'static [Self];

    /// The value's command-line spelling.
    fn name(self) -> &'static str;

    /// The value of that [`Named::name`]; the error lists every name.
    fn from_name(name: &str) -> Result<Self, String> {
        Self::ALL
            .iter()
            .copied()
            .find(|v| v.name() == name)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|v| v.name()).collect();
                format!(
                    "unknown {} `{name}` (one of {})",
                    Self::WHAT,
                    names.join(", ")
                )
            })
    }
}

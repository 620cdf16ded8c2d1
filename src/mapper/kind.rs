//! Which mapper, by name: the one choice the command line, the round trip and the golden manifest
//! share.

/// The two mappers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MapperKind {
    /// The 2018 YAnimoji rules (docs/seed-mapping.md).
    Seed,
    /// The model-based solver: fits pose and bounded weights to the avatar's landmark basis.
    Solve,
}

impl MapperKind {
    /// `seed` or `solve`.
    ///
    /// ```
    /// assert_eq!(yanimoji::mapper::MapperKind::Solve.name(), "solve");
    /// ```
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            MapperKind::Seed => "seed",
            MapperKind::Solve => "solve",
        }
    }
}

//! The log categories of every model: the names the runtime passes to the importer's logger and
//! fmi2SetDebugLogging accepts, and the LogCategories element of modelDescription.xml, from one
//! list ([`LogCategory::ALL`]) so that the two cannot disagree.

use std::ffi::CStr;

/// One log category.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LogCategory {
    /// Calls that returned fmi2Warning.
    StatusWarning,
    /// Calls that returned fmi2Discard.
    StatusDiscard,
    /// Calls that returned fmi2Error.
    StatusError,
    /// Calls that returned fmi2Fatal.
    StatusFatal,
    /// Every fmi2 call by name.
    Calls,
    /// Integrator choice and step statistics.
    Solver,
    /// Start values that initialization replaced.
    Initialization,
}

impl LogCategory {
    /// Every category, in the order of modelDescription.xml; `ALL[c.index()] == c`.
    pub const ALL: [LogCategory; 7] = [
        LogCategory::StatusWarning,
        LogCategory::StatusDiscard,
        LogCategory::StatusError,
        LogCategory::StatusFatal,
        LogCategory::Calls,
        LogCategory::Solver,
        LogCategory::Initialization,
    ];

    /// The number of categories (the length of a per-category table).
    pub const COUNT: usize = Self::ALL.len();

    /// The category's position in [`Self::ALL`], for per-category tables.
    #[inline]
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The name and the description of the category: the one place both are written.
    const fn entry(self) -> (&'static CStr, &'static str) {
        match self {
            LogCategory::StatusWarning => (c"logStatusWarning", "calls that returned fmi2Warning"),
            LogCategory::StatusDiscard => (
                c"logStatusDiscard",
                "calls that returned fmi2Discard (a step the integrator could not complete)",
            ),
            LogCategory::StatusError => (
                c"logStatusError",
                "calls that returned fmi2Error (refused calls: wrong state, bad arguments)",
            ),
            LogCategory::StatusFatal => (c"logStatusFatal", "calls that returned fmi2Fatal"),
            LogCategory::Calls => (
                c"logCalls",
                "every fmi2 call by name (fmi2Instantiate and fmi2SetupExperiment with their arguments)",
            ),
            LogCategory::Solver => (c"logSolver", "integrator choice and step statistics"),
            LogCategory::Initialization => (
                c"logInitialization",
                "start values that initialization replaced (states with initial=\"approx\", such as a static equilibrium), with the old and new values",
            ),
        }
    }

    /// The name as a C string, for the importer's logger (no allocation).
    #[inline]
    pub const fn c_name(self) -> &'static CStr {
        self.entry().0
    }

    /// The name (`logStatusError`, ...), as in modelDescription.xml.
    pub fn name(self) -> &'static str {
        self.c_name().to_str().expect("category names are ASCII")
    }

    /// The description, as in modelDescription.xml.
    pub const fn description(self) -> &'static str {
        self.entry().1
    }

    /// The category named `name`, if there is one.
    pub fn from_name(name: &str) -> Option<LogCategory> {
        Self::ALL
            .into_iter()
            .find(|c| c.c_name().to_bytes() == name.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::LogCategory;

    #[test]
    fn the_list_is_indexed_by_position_and_names_round_trip() {
        for (i, c) in LogCategory::ALL.into_iter().enumerate() {
            assert_eq!(c.index(), i);
            assert_eq!(LogCategory::from_name(c.name()), Some(c));
            assert!(c.name().starts_with("log") && !c.description().is_empty());
        }
        assert_eq!(LogCategory::from_name("noSuchCategory"), None);
    }
}

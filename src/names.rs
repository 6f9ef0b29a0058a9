//! Closed sets of named values (the controllers, the objectives, the export formats, the
//! sweep criteria, the env's observations and autoreset modes): each set's `ALL` and `name()`
//! are written once, beside the type, and `closed_set!` gives it, from those two, the parse
//! by name and the "expected one of …" text, the same for every set and every caller (the CLI's
//! value enums, the Python binding, the scenario files). `tests/it/names.rs` checks that the
//! Python stubs' `Literal`s are the sets' names.

/// A closed set of named values.
pub trait ClosedSet: Copy + Sized + 'static {
    /// What one value is called in messages (`controller`, `objective`): the field's name.
    const WHAT: &'static str;

    /// Every value, in order.
    fn all() -> &'static [Self];

    /// The value's name.
    fn name_of(self) -> &'static str;

    /// The names, for a message: `ismc, smc, super_twisting, …`.
    #[must_use]
    fn expected() -> String {
        Self::all()
            .iter()
            .map(|v| v.name_of())
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The value called `name` (surrounding spaces ignored).
    ///
    /// # Errors
    /// [`crate::Error::InvalidInput`] naming [`ClosedSet::WHAT`] and every name.
    fn parse(name: &str) -> crate::Result<Self> {
        let name = name.trim();
        Self::all()
            .iter()
            .copied()
            .find(|v| v.name_of() == name)
            .ok_or_else(|| {
                crate::Error::input(
                    Self::WHAT,
                    format!(
                        "unknown {} `{name}`; expected one of {}",
                        Self::WHAT,
                        Self::expected()
                    ),
                )
            })
    }
}

/// Makes `$t` (with an inherent `ALL` array and `name(self)`) a [`ClosedSet`] called `$what`,
/// and gives it the inherent `from_name` every caller uses.
macro_rules! closed_set {
    ($t:ty, $what:literal) => {
        impl $crate::names::ClosedSet for $t {
            const WHAT: &'static str = $what;

            fn all() -> &'static [Self] {
                &<$t>::ALL
            }

            fn name_of(self) -> &'static str {
                self.name()
            }
        }

        impl $t {
            /// The value called `name`, one of `ALL`'s names.
            ///
            /// # Errors
            /// [`crate::Error::InvalidInput`] naming the set and every name it has.
            pub fn from_name(name: &str) -> $crate::Result<Self> {
                <$t as $crate::names::ClosedSet>::parse(name)
            }
        }
    };
}
pub(crate) use closed_set;

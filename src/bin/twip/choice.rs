//! The library's named choices as clap [`ValueEnum`](clap::ValueEnum)s, so that `--help`
//! lists their values and clap refuses any other. Each list is the library's own `ALL` and
//! each name its `name()`: no value is spelled here.

/// A clap value enum over a library type with `ALL` and `name()`.
macro_rules! choice {
    ($(#[$doc:meta])* $wrap:ident($lib:ty)) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy)]
        pub struct $wrap(pub $lib);

        impl $wrap {
            const VARIANTS: [$wrap; <$lib>::ALL.len()] = {
                let all = <$lib>::ALL;
                let mut out = [$wrap(all[0]); <$lib>::ALL.len()];
                let mut i = 0;
                while i < all.len() {
                    out[i] = $wrap(all[i]);
                    i += 1;
                }
                out
            };
        }

        impl clap::ValueEnum for $wrap {
            fn value_variants<'a>() -> &'a [Self] {
                &Self::VARIANTS
            }

            fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
                Some(clap::builder::PossibleValue::new(self.0.name()))
            }
        }
    };
}

choice!(
    /// `--controller`: a built-in law ([`twip::ismc::ControllerKind::ALL`]).
    Controller(twip::ismc::ControllerKind)
);
choice!(
    /// `export --format` ([`twip::io::export::ExportFormat::ALL`]).
    Format(twip::io::export::ExportFormat)
);
choice!(
    /// `tune --objective` ([`twip::study::tune::Objective::ALL`]).
    Objective(twip::study::tune::Objective)
);
choice!(
    /// `sweep --criterion` ([`twip::sweep::Criterion::ALL`]).
    Criterion(twip::sweep::Criterion)
);

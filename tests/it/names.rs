//! The closed sets (`twip::names::ClosedSet`): one place per set. The Python stubs' `Literal`s
//! are the sets' names in order, every name parses back to its value, and another name is
//! refused with the set's name and every value it has.

use std::path::Path;

use twip::names::ClosedSet;

/// The strings of the `Literal[...]` named `alias` in the stubs.
fn literal(stubs: &str, alias: &str) -> Vec<String> {
    let start = stubs
        .find(&format!("{alias} = Literal["))
        .unwrap_or_else(|| panic!("no {alias} in the stubs"));
    let body = &stubs[start..];
    let body = &body[body.find('[').expect("[") + 1..body.find(']').expect("]")];
    body.split(',')
        .map(|s| s.trim().trim_matches('"').to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

fn names<T: ClosedSet>() -> Vec<String> {
    T::all().iter().map(|v| v.name_of().to_string()).collect()
}

/// Every value parses from its name, and a wrong name is refused naming the set and all names.
fn round_trip<T: ClosedSet + PartialEq + std::fmt::Debug>() -> usize {
    for &v in T::all() {
        assert_eq!(T::parse(v.name_of()).expect("its own name"), v);
        assert_eq!(
            T::parse(&format!("  {} ", v.name_of())).expect("trimmed"),
            v
        );
    }
    let e = T::parse("no-such-name").expect_err("refused").to_string();
    assert!(e.contains(T::WHAT) && e.contains("no-such-name"), "{e}");
    for &v in T::all() {
        assert!(e.contains(v.name_of()), "{e} lacks {}", v.name_of());
    }
    assert!(!e.contains("--"), "a library message names no flag: {e}");
    T::all().len()
}

#[test]
fn the_python_literals_are_the_closed_sets() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let stubs = std::fs::read_to_string(root.join("python/twip/_twip.pyi")).expect("stubs");
    use twip::ismc::ControllerKind;
    use twip::study::balance::{Autoreset, Observe};
    use twip::study::tune::Objective;
    assert_eq!(
        literal(&stubs, "_ControllerName"),
        names::<ControllerKind>()
    );
    assert_eq!(literal(&stubs, "_Observe"), names::<Observe>());
    assert_eq!(literal(&stubs, "_Objective"), names::<Objective>());
    assert_eq!(literal(&stubs, "_Stop"), names::<twip::study::stop::Stop>());
    // The autoreset modes, then Gymnasium's two spellings the binding takes too.
    let mut modes = names::<Autoreset>();
    modes.extend(["NextStep".to_string(), "SameStep".to_string()]);
    assert_eq!(literal(&stubs, "_AutoresetMode"), modes);
}

#[test]
fn every_closed_set_parses_its_names_and_refuses_others_naming_them_all() {
    let checked = round_trip::<twip::ismc::ControllerKind>()
        + round_trip::<twip::study::tune::Objective>()
        + round_trip::<twip::study::stop::Stop>()
        + round_trip::<twip::io::export::ExportFormat>()
        + round_trip::<twip::sweep::Criterion>()
        + round_trip::<twip::study::balance::Observe>()
        + round_trip::<twip::study::balance::Autoreset>();
    assert_eq!(checked, 6 + 4 + 3 + 3 + 2 + 2 + 3);
}

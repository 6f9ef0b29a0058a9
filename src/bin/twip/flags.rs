//! The library names fields (`max_hf`, `hold_out`); the command line names flags
//! (`--max-hf`). This is the one place they meet: a field is found among the verb's arguments
//! by its clap id (the `Args` struct's field) or by its long name.

/// The command line's name for the library's field `field`: the flag of the verb run
/// (`std::env::args`' first) whose id or long name it is (`--max-hf`), or the argument's value
/// name for a positional one (`LOG`); the field itself where no argument of the verb has it.
pub fn flag_of(cli: &clap::Command, field: &str) -> String {
    let verb = std::env::args().nth(1).unwrap_or_default();
    let Some(sub) = cli.find_subcommand(&verb) else {
        return field.to_string();
    };
    let long = field.replace('_', "-");
    // The verb's own arguments, then its subcommands' (`twip sweep merge`).
    let args = sub
        .get_arguments()
        .chain(sub.get_subcommands().flat_map(clap::Command::get_arguments));
    for arg in args {
        if arg.get_id().as_str() == field || arg.get_long() == Some(long.as_str()) {
            return match arg.get_long() {
                Some(long) => format!("--{long}"),
                None => arg
                    .get_value_names()
                    .and_then(|v| v.first())
                    .map_or_else(|| field.to_uppercase(), ToString::to_string),
            };
        }
    }
    field.to_string()
}

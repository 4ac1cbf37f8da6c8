//! The command line a command was given, kept to print the commands that continue it (resume
//! it, rerun one unit): every argument the user gave is repeated, in the user's order, so that
//! `--threads 1`, `--max-minutes 90`, `--yes`, `--shard 2/8` (and any flag added later) are not
//! lost; only the arguments a hint replaces are left out. The words are quoted for the shell
//! ([`crate::store::shell`]).
//!
//! It is read from clap's matches, not from the raw arguments, so that `--threads=1` and
//! `--threads 1` are the same argument, and a flag is known by its id.

use std::ffi::OsString;

use clap::ArgMatches;
use clap::parser::ValueSource;

use crate::store::shell;

/// One argument as given: its clap id, where it stood, and its words (`--out`, `DIR`).
#[derive(Debug, Clone, PartialEq, Eq)]
struct Given {
    id: String,
    position: usize,
    words: Vec<OsString>,
}

/// The arguments given to one subcommand, in the user's order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Invocation {
    /// `fogcal run`, ...: the words before the arguments.
    command: Vec<OsString>,
    given: Vec<Given>,
}

impl Invocation {
    /// `fogcal SUBCOMMAND` with no arguments (what `fogcal` alone runs).
    pub fn bare(subcommand: &str) -> Self {
        Self {
            command: vec!["fogcal".into(), subcommand.into()],
            given: Vec::new(),
        }
    }

    /// The arguments of `subcommand` (defined by `cmd`) that `matches` holds from the command
    /// line (defaults are left out: they are the defaults of the next run too).
    pub fn from_matches(subcommand: &str, cmd: &clap::Command, matches: &ArgMatches) -> Self {
        let mut given: Vec<Given> = cmd
            .get_arguments()
            .filter_map(|arg| {
                let id = arg.get_id().as_str();
                if matches.value_source(id) != Some(ValueSource::CommandLine) {
                    return None;
                }
                let position = matches.index_of(id).unwrap_or(usize::MAX);
                Some(Given {
                    id: id.to_string(),
                    position,
                    words: words_of(arg, matches),
                })
            })
            .collect();
        given.sort_by_key(|g| g.position);
        Self {
            command: vec!["fogcal".into(), subcommand.into()],
            given,
        }
    }

    /// Whether the argument `id` was given.
    pub fn has(&self, id: &str) -> bool {
        self.given.iter().any(|g| g.id == id)
    }

    /// Without the arguments `ids`.
    pub fn without(&self, ids: &[&str]) -> Self {
        let mut s = self.clone();
        s.given.retain(|g| !ids.contains(&g.id.as_str()));
        s
    }

    /// With the argument `id` given as `words`: in its place when it was given, else at the end.
    pub fn with<I, S>(&self, id: &str, words: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<OsString>,
    {
        let words: Vec<OsString> = words.into_iter().map(Into::into).collect();
        let mut s = self.clone();
        match s.given.iter_mut().find(|g| g.id == id) {
            Some(g) => g.words = words,
            None => s.given.push(Given {
                id: id.to_string(),
                position: usize::MAX,
                words,
            }),
        }
        s
    }

    /// The command line, quoted for the shell.
    pub fn to_shell(&self) -> String {
        shell::join(
            self.command
                .iter()
                .chain(self.given.iter().flat_map(|g| g.words.iter())),
        )
    }
}

/// The words of one given argument: its value (positional), `--flag` (once per occurrence), or
/// `--flag VALUE` per value.
fn words_of(arg: &clap::Arg, matches: &ArgMatches) -> Vec<OsString> {
    let id = arg.get_id().as_str();
    let Some(long) = arg.get_long().map(|l| OsString::from(format!("--{l}"))) else {
        return raw_values(matches, id);
    };
    if !arg.get_action().takes_values() {
        let times = match arg.get_action() {
            clap::ArgAction::Count => usize::from(matches.get_count(id)),
            _ => 1,
        };
        return vec![long; times];
    }
    raw_values(matches, id)
        .into_iter()
        .flat_map(|v| [long.clone(), v])
        .collect()
}

fn raw_values(matches: &ArgMatches, id: &str) -> Vec<OsString> {
    matches
        .get_raw(id)
        .map(|values| values.map(OsString::from).collect())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{Arg, ArgAction, Command};

    fn cmd() -> Command {
        Command::new("run")
            .arg(Arg::new("sweep"))
            .arg(Arg::new("out").long("out"))
            .arg(Arg::new("threads").long("threads").default_value("0"))
            .arg(Arg::new("yes").long("yes").action(ArgAction::SetTrue))
            .arg(Arg::new("only").long("only").action(ArgAction::Append))
    }

    fn invocation(args: &[&str]) -> Invocation {
        let c = cmd();
        let m = c.clone().get_matches_from(args);
        Invocation::from_matches("run", &c, &m)
    }

    #[test]
    fn every_given_argument_is_kept_in_order_and_defaults_are_not() {
        let i = invocation(&[
            "run",
            "--yes",
            "my sweep.toml",
            "--threads=1",
            "--only",
            "a",
            "--only",
            "b",
        ]);
        assert_eq!(
            i.to_shell(),
            "fogcal run --yes 'my sweep.toml' --threads 1 --only a --only b"
        );
        assert!(!invocation(&["run"]).has("threads"));
        assert_eq!(invocation(&["run"]).to_shell(), "fogcal run");
    }

    #[test]
    fn arguments_are_replaced_in_place_or_added() {
        let i = invocation(&["run", "s.toml", "--out", "o", "--only", "a", "--yes"]);
        assert_eq!(
            i.without(&["only"])
                .with("out", ["--out", "x y"])
                .to_shell(),
            "fogcal run s.toml --out 'x y' --yes"
        );
        assert_eq!(
            i.without(&["out", "only"])
                .with("resume", ["--resume"])
                .to_shell(),
            "fogcal run s.toml --yes --resume"
        );
    }
}

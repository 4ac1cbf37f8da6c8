//! Words for a POSIX shell (bash, sh, zsh): every command that fogcal prints for the user to
//! paste (resume and `--only` hints, the commands in error messages that rebuild a table, the
//! Slurm scripts and their submission line) quotes its paths and values with [`quote`], so that
//! a folder named `my runs/é $1` survives the paste. It lives in the store, the lowest layer
//! whose messages name paths in commands; the application builds its hints with it too.
//!
//! Convention: a word made only of characters no shell treats specially (letters, digits and
//! `-_./=:,+@%`) is printed as it is, so that common hints stay readable; any other word is put
//! in single quotes, inside which the shell expands nothing, and a single quote in it is
//! written `'\''` (close, an escaped quote, reopen).

use std::ffi::OsStr;

/// Whether `c` means nothing to the shell anywhere in a word.
fn is_plain(c: char) -> bool {
    c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c)
}

/// `word` as one shell word: unchanged when it is plain, else single-quoted.
pub fn quote(word: &str) -> String {
    if !word.is_empty() && word.chars().all(is_plain) {
        return word.to_string();
    }
    format!("'{}'", word.replace('\'', r"'\''"))
}

/// [`quote`] of a path or other OS string (a part that is not UTF-8 is replaced by U+FFFD).
pub fn quote_os(word: &OsStr) -> String {
    quote(&word.to_string_lossy())
}

/// The words, each quoted, joined by spaces: a command line to paste.
pub fn join<I, S>(words: I) -> String
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    words
        .into_iter()
        .map(|w| quote_os(w.as_ref()))
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What bash makes of `line`: its words, as `printf '%s\0'` prints them.
    fn bash_words(line: &str) -> Vec<String> {
        let out = std::process::Command::new("bash")
            .arg("-c")
            .arg(format!("printf '%s\\0' {line}"))
            .output()
            .expect("bash runs");
        assert!(out.status.success(), "bash -c failed on {line}");
        let text = String::from_utf8(out.stdout).unwrap();
        text.split_terminator('\0').map(str::to_string).collect()
    }

    #[test]
    fn every_word_survives_a_round_trip_through_bash() {
        let words = [
            "plain/path-1.toml",
            "dir with spaces/mid é.toml",
            "it's",
            "'",
            "''",
            "\"double\" quotes",
            "$HOME and ${x} and $(echo no) and `echo no`",
            "back\\slash",
            "tab\there",
            "new\nline",
            "glob * ? [a] ~user",
            "semi;colon & amp | pipe > gt < lt",
            "!bang #hash",
            "",
            "-",
            "sigma=1e-7,seed=3",
        ];
        for w in words {
            assert_eq!(bash_words(&quote(w)), [w], "{w:?} quoted as {}", quote(w));
        }
        // All at once, as a command line.
        assert_eq!(bash_words(&join(words)), words);
    }

    #[test]
    fn plain_words_stay_readable() {
        assert_eq!(quote("results/smoke"), "results/smoke");
        assert_eq!(quote("--threads"), "--threads");
        assert_eq!(quote("sigma=1e-7,seed=3"), "sigma=1e-7,seed=3");
        assert_eq!(quote("a b"), "'a b'");
        assert_eq!(quote("it's"), r"'it'\''s'");
        assert_eq!(quote(""), "''");
        assert_eq!(quote("~"), "'~'");
    }
}

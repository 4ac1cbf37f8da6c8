//! Issue 6: loading a configuration never panics; it succeeds or names a key or a position.
//!
//! Valid sweep files are mutated at random: truncated, a number replaced by another (negative,
//! huge, tiny, non-finite spellings), a key renamed, a value replaced by one of another type.

use fogcal::config::{Config, PAPER_TOML};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

/// Byte ranges `(start, end)` of tokens in a text.
type Spans = Vec<(usize, usize)>;

/// Byte ranges of the numbers and of the keys of a TOML text (a light scan, enough to mutate).
fn tokens(text: &str) -> (Spans, Spans) {
    let (mut numbers, mut keys) = (Vec::new(), Vec::new());
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c == b'#' {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if c.is_ascii_digit() || (c == b'-' && i + 1 < b.len() && b[i + 1].is_ascii_digit())
        {
            let s = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'.' || b[i] == b'-') {
                i += 1;
            }
            numbers.push((s, i));
            continue;
        } else if c.is_ascii_alphabetic() || c == b'_' {
            let s = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
            let rest = text[i..].trim_start();
            if rest.starts_with('=') {
                keys.push((s, i));
            }
            continue;
        }
        i += 1;
    }
    (numbers, keys)
}

#[derive(Debug, Clone)]
enum Mutation {
    Truncate(usize),
    Number(usize, String),
    RenameKey(usize, String),
    Retype(usize, String),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let numbers = prop_oneof![
        Just("-1".to_string()),
        Just("0".to_string()),
        Just("1e308".to_string()),
        Just("-1e-320".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("45".to_string()),
        Just("4294967296".to_string()),
        any::<f64>().prop_map(|x| format!("{x:e}")),
        any::<i64>().prop_map(|x| x.to_string()),
    ];
    let retyped = prop_oneof![
        Just("\"text\"".to_string()),
        Just("true".to_string()),
        Just("[1, 2]".to_string()),
        Just("{ a = 1 }".to_string()),
        Just("[]".to_string()),
    ];
    prop_oneof![
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), numbers).prop_map(|(i, n)| Mutation::Number(i, n)),
        (any::<usize>(), "[a-z_]{1,3}").prop_map(|(i, s)| Mutation::RenameKey(i, s)),
        (any::<usize>(), retyped).prop_map(|(i, v)| Mutation::Retype(i, v)),
    ]
}

fn apply(text: &str, m: &Mutation) -> String {
    let (numbers, keys) = tokens(text);
    let nothing_to_mutate = match m {
        Mutation::Truncate(_) => false,
        Mutation::RenameKey(..) => keys.is_empty(),
        _ => numbers.is_empty(),
    };
    if nothing_to_mutate {
        return text.to_string();
    }
    match m {
        Mutation::Truncate(i) => {
            let mut cut = i % (text.len() + 1);
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text[..cut].to_string()
        }
        Mutation::Number(i, n) => {
            let (s, e) = numbers[i % numbers.len()];
            format!("{}{n}{}", &text[..s], &text[e..])
        }
        Mutation::RenameKey(i, suffix) => {
            let (_, e) = keys[i % keys.len()];
            format!("{}{suffix}{}", &text[..e], &text[e..])
        }
        Mutation::Retype(i, v) => {
            let (s, e) = numbers[i % numbers.len()];
            format!("{}{v}{}", &text[..s], &text[e..])
        }
    }
}

proptest! {
    // The regressions file stays beside this file (proptest's default would look for
    // tests/proptest-regressions/config_fuzz.txt, now that tests/it/ has a main.rs).
    #![proptest_config(ProptestConfig {
        cases: 2000,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn issue_6_mutated_configurations_load_or_name_a_key_or_position(
        mutations in prop::collection::vec(mutation(), 1..4),
    ) {
        let mut text = PAPER_TOML.to_string();
        for m in &mutations {
            text = apply(&text, m);
        }
        let loaded = std::panic::catch_unwind(|| Config::from_toml(&text, "mutated.toml"));
        prop_assert!(loaded.is_ok(), "loading panicked on:\n{}", text);
        if let Err(e) = loaded.unwrap() {
            let msg = e.to_string();
            let names_key = msg.contains("configuration key `") || msg.contains("field `");
            let names_position = msg.contains("line ") && msg.contains("column ");
            prop_assert!(names_key || names_position, "unhelpful error {msg:?} for:\n{text}");
        }
    }
}

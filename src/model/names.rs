//! The spellings of the model's enumerated parameters: methods, solvers, estimated quantities,
//! feedback, alignment and navigation axes, as the sweep file, the command line and the tables write them.
//!
//! One list per type ([`Named::NAMES`]), so that the parsers at the edges (the configuration, the
//! command line) and the table writers agree on every spelling without the model knowing serde
//! or clap. The first name of a variant is its spelling; later ones are accepted aliases.

/// An enumerated parameter with fixed spellings.
pub trait Named: Copy + PartialEq + Sized + 'static {
    /// What a value of the type is called in messages ("solver").
    const WHAT: &'static str;
    /// Every variant with its names, in the model's order: the first entry of a variant is its
    /// spelling, any later entry an alias.
    const NAMES: &'static [(&'static str, Self)];

    /// The spelling of `self`.
    fn spelling(self) -> &'static str {
        Self::NAMES[self.name_index()].0
    }

    /// The index of `self`'s spelling in [`Self::NAMES`] (its first entry there): what the
    /// checkpoint batches store, and where the tables' string columns take it from.
    fn name_index(self) -> usize {
        Self::NAMES
            .iter()
            .position(|(_, v)| *v == self)
            .expect("every variant has a name")
    }

    /// The variant spelled `name` (or one of its aliases).
    fn from_name(name: &str) -> Option<Self> {
        Self::NAMES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| *v)
    }

    /// The spellings, without aliases, in the model's order.
    fn spellings() -> Vec<&'static str> {
        let mut out: Vec<&'static str> = Vec::new();
        for (n, v) in Self::NAMES {
            if Self::NAMES.iter().find(|(_, w)| w == v).map(|(m, _)| m) == Some(n) {
                out.push(n);
            }
        }
        out
    }

    /// Parse `name`, or say which spellings exist.
    fn parse_name(name: &str) -> Result<Self, String> {
        Self::from_name(name).ok_or_else(|| {
            let list = Self::spellings()
                .iter()
                .map(|s| format!("`{s}`"))
                .collect::<Vec<_>>()
                .join(", ");
            format!("unknown {} `{name}`, expected one of {list}", Self::WHAT)
        })
    }
}

/// `n` and the noun, plural unless `n` is 1: "1 seed", "4 seeds", "1 noise level" (every
/// noun fogcal counts takes an "s").
pub fn counted(n: u64, noun: &str) -> String {
    match n {
        1 => format!("1 {noun}"),
        n => format!("{n} {noun}s"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::alignment::Alignment;
    use crate::model::calibration::Solver;
    use crate::model::coefficients::Quantity;
    use crate::model::spec::{Feedback, Method};
    use crate::model::turntable::NavAxis;

    fn round_trip<T: Named + std::fmt::Debug>() {
        for (_, v) in T::NAMES {
            assert_eq!(T::from_name(v.spelling()), Some(*v));
        }
        assert!(T::parse_name("nonsense").unwrap_err().contains(T::WHAT));
    }

    #[test]
    fn counts_of_one_are_singular() {
        assert_eq!(counted(1, "seed"), "1 seed");
        assert_eq!(counted(0, "seed"), "0 seeds");
        assert_eq!(counted(2, "noise level"), "2 noise levels");
    }

    #[test]
    fn every_spelling_reads_back() {
        round_trip::<Method>();
        round_trip::<Solver>();
        round_trip::<Feedback>();
        round_trip::<Alignment>();
        round_trip::<NavAxis>();
        round_trip::<Quantity>();
        // Every quantity has its own spelling, in the paper's order.
        assert_eq!(
            Quantity::spellings(),
            Quantity::ALL.map(Quantity::name).to_vec()
        );
        assert_eq!(NavAxis::from_name("u"), Some(NavAxis::Up));
        assert_eq!(NavAxis::spellings(), ["north", "up", "east"]);
        assert_eq!(
            Solver::spellings(),
            ["closed-form", "filter", "least-squares", "vector"]
        );
    }
}

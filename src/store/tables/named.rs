//! The columns that hold a model enum by its spelling: `method`, `solver` and `quantity`.
//!
//! Inside the program these are [`Method`](crate::model::spec::Method),
//! [`Solver`](crate::model::calibration::Solver) and
//! [`Quantity`](crate::model::coefficients::Quantity); in the files they are the
//! [`Named`] spellings (`"paper"`, `"closed-form"`, `"dk_x"`, ...). Reading turns a spelling back
//! into the enum, and a spelling this version does not know is an error naming the file, the
//! column, the row and the value. Rows sort by the spellings, as the string columns of the files
//! do (so `D_xy` comes before `dk_x`), never by the enums' order.

use std::cmp::Ordering;

use super::TableError;
use super::frame::Columns;
use crate::model::names::Named;

impl Columns<'_> {
    /// A string column read as the [`Named`] values it spells.
    pub fn named<T: Named>(&self, name: &'static str) -> Result<Vec<T>, TableError> {
        self.str(name)?
            .into_iter()
            .enumerate()
            .map(|(row, text)| {
                T::from_name(&text).ok_or_else(|| TableError::UnknownName {
                    path: self.path.to_path_buf(),
                    column: name,
                    row,
                    value: text,
                    expected: T::spellings()
                        .iter()
                        .map(|s| format!("`{s}`"))
                        .collect::<Vec<_>>()
                        .join(", "),
                })
            })
            .collect()
    }
}

/// The order of two values in the tables: that of their spellings.
pub fn by_spelling<T: Named>(a: T, b: T) -> Ordering {
    a.spelling().cmp(b.spelling())
}

//! The groups of quantities that share a figure: the paper's figures 2-4 (scale factors,
//! biases, misalignment differences), a fourth for the vector solver's six angles, and with
//! accelerometer errors in the truth (issue 16) three for the accelerometers' biases, scale
//! factors and misalignments (`fig6a`-`fig6c`). Every quantity belongs to exactly one group.

use crate::model::coefficients::{Quantity, QuantityGroup};

/// One group: its file stem, its title and the model's group of its members.
struct Group {
    stem: &'static str,
    title: &'static str,
    members: QuantityGroup,
}

const GROUPS: [Group; 7] = [
    Group {
        stem: "fig2_scale_factors",
        title: "Scale factors dk",
        members: QuantityGroup::ScaleFactors,
    },
    Group {
        stem: "fig3_biases",
        title: "Biases w_n",
        members: QuantityGroup::Biases,
    },
    Group {
        stem: "fig4_misalignment_differences",
        title: "Misalignment differences D",
        members: QuantityGroup::MisalignmentDifferences,
    },
    Group {
        stem: "fig4b_misalignment_angles",
        title: "Misalignment angles v (vector solver, Kalman filter)",
        members: QuantityGroup::MisalignmentAngles,
    },
    Group {
        stem: "fig6a_accelerometer_biases",
        title: "Accelerometer biases acc_b",
        members: QuantityGroup::AccelerometerBiases,
    },
    Group {
        stem: "fig6b_accelerometer_scale_factors",
        title: "Accelerometer scale factors acc_k",
        members: QuantityGroup::AccelerometerScaleFactors,
    },
    Group {
        stem: "fig6c_accelerometer_misalignments",
        title: "Accelerometer misalignments acc_v",
        members: QuantityGroup::AccelerometerMisalignments,
    },
];

/// The figures' groups of `quantities` (taken in the order given): `(file stem, title, members)`
/// for every group with members, in the figures' order.
pub(crate) fn quantity_groups(
    quantities: impl Iterator<Item = Quantity> + Clone,
) -> Vec<(&'static str, &'static str, Vec<Quantity>)> {
    GROUPS
        .iter()
        .map(|g| {
            let members: Vec<Quantity> = quantities
                .clone()
                .filter(|q| q.group() == g.members)
                .collect();
            (g.stem, g.title, members)
        })
        .filter(|(_, _, members)| !members.is_empty())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::calibration::Solver;
    use crate::model::spec::Method;

    #[test]
    fn the_groups_partition_the_quantities() {
        for q in Quantity::ALL {
            assert_eq!(
                GROUPS.iter().filter(|g| g.members == q.group()).count(),
                1,
                "{q}"
            );
        }
        let groups = quantity_groups(Quantity::ALL.into_iter());
        let flat: Vec<Quantity> = groups.iter().flat_map(|g| g.2.clone()).collect();
        assert_eq!(flat, Quantity::ALL);
        assert_eq!(groups[3].0, "fig4b_misalignment_angles");
        assert_eq!(groups[4].0, "fig6a_accelerometer_biases");
        assert_eq!(groups[6].2.len(), 6);
        // Only groups with members.
        let one = quantity_groups([Quantity::WnY, Quantity::DkZ].into_iter());
        assert_eq!(one.len(), 2);
        assert_eq!(
            (one[0].0, one[0].2.as_slice()),
            ("fig2_scale_factors", &[Quantity::DkZ][..])
        );
    }

    #[test]
    fn the_enums_order_is_the_figures_order() {
        // Figures, documents and `fogcal summary` sort by the enums: the paper method first,
        // the quantities in the paper's order, the solvers by name.
        assert!(Quantity::ALL.windows(2).all(|w| w[0] < w[1]));
        assert!(Method::ALL.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(Method::ALL[0], Method::Paper);
        assert!(
            Solver::ALL
                .windows(2)
                .all(|w| w[0] < w[1] && w[0].name() < w[1].name())
        );
    }
}

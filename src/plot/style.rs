//! How a quantity is drawn in the figures against sigma (issue 13): a colour of its own among
//! 27 (by its place in the model's order, so `dk_x` has the same colour in every figure), a
//! marker of its group (scale factors circles, biases triangles, misalignment differences
//! squares, misalignment angles crosses) and, for the angles `v_*`, a dashed line: colour,
//! marker and line tell the 15 quantities of the vector solver's method comparison apart even
//! where two colours look alike. The accelerometer quantities (issue 16) have the markers of
//! their gyro counterparts' groups (biases triangles, scale factors circles, misalignments
//! crosses), dashed lines, and twelve colours of their own (tab20's light ones and two more).

use plotters::element::ComposedElement;
use plotters::prelude::*;

use crate::model::coefficients::Quantity;

/// 27 distinct colours: matplotlib's tab10, then five darker ones for the misalignment angles
/// beyond the tenth quantity, then twelve for the accelerometers. Every figure takes its colours
/// from here (the quantities by their place in the model's order, the methods of the figures
/// across the grid and the solvers of the figures against an axis by theirs).
pub(crate) const PALETTE: [RGBColor; 27] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(0, 45, 120),
    RGBColor(120, 0, 40),
    RGBColor(0, 100, 70),
    RGBColor(230, 171, 2),
    RGBColor(80, 20, 130),
    RGBColor(174, 199, 232),
    RGBColor(255, 187, 120),
    RGBColor(152, 223, 138),
    RGBColor(255, 152, 150),
    RGBColor(197, 176, 213),
    RGBColor(196, 156, 148),
    RGBColor(247, 182, 210),
    RGBColor(199, 199, 199),
    RGBColor(219, 219, 141),
    RGBColor(158, 218, 229),
    RGBColor(110, 110, 0),
    RGBColor(0, 150, 150),
];

/// The marker of a quantity group.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Marker {
    /// Scale factors `dk_*`.
    Circle,
    /// Biases `w_n*`.
    Triangle,
    /// Misalignment differences `D_*`.
    Square,
    /// Misalignment angles `v_*`.
    Cross,
}

/// How one quantity is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct QuantityStyle {
    /// Its colour.
    pub colour: RGBColor,
    /// Its group's marker.
    pub marker: Marker,
    /// A dashed line (the angles `v_*`), else solid.
    pub dashed: bool,
}

/// The style of `q`.
pub(crate) fn of(q: Quantity) -> QuantityStyle {
    use crate::model::coefficients::QuantityGroup as G;
    let i = Quantity::ALL.iter().position(|&x| x == q).unwrap_or(0);
    let marker = match q.group() {
        G::ScaleFactors | G::AccelerometerScaleFactors => Marker::Circle,
        G::Biases | G::AccelerometerBiases => Marker::Triangle,
        G::MisalignmentDifferences => Marker::Square,
        G::MisalignmentAngles | G::AccelerometerMisalignments => Marker::Cross,
    };
    QuantityStyle {
        colour: PALETTE[i],
        marker,
        dashed: marker == Marker::Cross || q.is_accelerometer(),
    }
}

/// A point on the drawing, pixels.
type Pixel = (i32, i32);

/// A legend sample: two line segments and a polygon, in pixels.
pub(crate) type LegendSample<DB> = ComposedElement<
    Pixel,
    DB,
    PathElement<Pixel>,
    ComposedElement<Pixel, DB, PathElement<Pixel>, Polygon<Pixel>>,
>;

impl QuantityStyle {
    /// The legend's sample at `(x, y)` (pixels): a line `length` long (two dashes for a dashed
    /// line) with the marker, as a filled polygon, in its middle.
    pub(crate) fn legend_sample<DB: DrawingBackend>(
        &self,
        (x, y): (i32, i32),
        length: i32,
    ) -> LegendSample<DB> {
        let line = self.colour.stroke_width(3);
        let (first, second) = if self.dashed {
            let third = length / 3;
            (vec![(0, 0), (third, 0)], vec![(2 * third, 0), (length, 0)])
        } else {
            (vec![(0, 0), (length, 0)], vec![(length, 0), (length, 0)])
        };
        let marker: Vec<(i32, i32)> = outline(self.marker)
            .iter()
            .map(|&(dx, dy)| (length / 2 + dx, dy))
            .collect();
        EmptyElement::at((x, y))
            + PathElement::new(first, line)
            + PathElement::new(second, line)
            + Polygon::new(marker, self.colour.filled())
    }
}

/// The outline of a marker as a polygon around (0, 0), pixels (y down), about 10 pixels wide.
fn outline(marker: Marker) -> Vec<(i32, i32)> {
    match marker {
        Marker::Circle => vec![
            (5, 0),
            (4, 3),
            (0, 5),
            (-4, 3),
            (-5, 0),
            (-4, -3),
            (0, -5),
            (4, -3),
        ],
        Marker::Triangle => vec![(0, -6), (6, 5), (-6, 5)],
        Marker::Square => vec![(-4, -4), (4, -4), (4, 4), (-4, 4)],
        // An X of two bars 3 pixels thick.
        Marker::Cross => vec![
            (-5, -3),
            (-3, -5),
            (0, -2),
            (3, -5),
            (5, -3),
            (2, 0),
            (5, 3),
            (3, 5),
            (0, 2),
            (-3, 5),
            (-5, 3),
            (-2, 0),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quantities_are_told_apart() {
        // Distinct colours, and (colour, marker, line) distinct even where colours would be
        // confused by a reader: every pair differs in colour and the groups in marker.
        let styles: Vec<QuantityStyle> = Quantity::ALL.iter().map(|&q| of(q)).collect();
        for (i, a) in styles.iter().enumerate() {
            for b in &styles[i + 1..] {
                assert_ne!(a.colour, b.colour);
            }
        }
        assert_eq!(of(Quantity::DkX).marker, Marker::Circle);
        assert_eq!(of(Quantity::WnY).marker, Marker::Triangle);
        assert_eq!(of(Quantity::DYz).marker, Marker::Square);
        assert!(of(Quantity::VYx).dashed && !of(Quantity::DkX).dashed);
        // dk_x and v_yx, one colour before (issue 13): now colour, marker and line differ.
        let (a, b) = (of(Quantity::DkX), of(Quantity::VYx));
        assert!(a.colour != b.colour && a.marker != b.marker && a.dashed != b.dashed);
        // An accelerometer quantity and its gyro counterpart: same marker, other colour and line.
        let (a, b) = (of(Quantity::DkX), of(Quantity::AccKX));
        assert!(a.colour != b.colour && a.marker == b.marker && a.dashed != b.dashed);
    }
}

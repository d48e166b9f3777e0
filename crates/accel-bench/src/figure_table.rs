//! The columns of the tables of error figures against the exact reference: how each figure of an
//! [`ErrorFigures`] is written in a cell, defined once for `validate`'s table, the stress suite's
//! tables and summary.md's errors table. Each table lists the columns it shows with its own
//! headers (and, in plain text, widths), so every header stands next to the cell it heads.

use accel_core::exact::ErrorFigures;

/// A figure column: which figure of [`ErrorFigures`] a table cell shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FigureColumn {
    /// Rays compared.
    Rays,
    /// Rays the exact reference says hit.
    ExactHits,
    /// False misses.
    FalseMiss,
    /// False hits.
    FalseHit,
    /// Wrong primitives.
    WrongPrim,
    /// Neighbour hits (exact t, the triangle next to the exact one).
    Neighbour,
    /// Invalid hits.
    InvalidHit,
    /// Invalid hits at an exact t outside the interval.
    TOutside,
    /// Self-hits (the `none` text without secondary rays).
    SelfHit,
    /// Self-hits of the secondary rays as `self_hits/secondary_rays` (`none` without any).
    SelfHitOfSecondary,
    /// Mean ULP distance of t, three decimals.
    UlpMean,
    /// 99th percentile ULP distance of t.
    UlpP99,
    /// Largest ULP distance of t.
    UlpMax,
}

impl FigureColumn {
    /// The cell of `f` in this column; `none` where the figure does not apply (self-hits of a
    /// set without secondary rays).
    pub fn cell(self, f: &ErrorFigures, none: &str) -> String {
        let self_hits = |text: String| {
            if f.secondary_rays > 0 {
                text
            } else {
                none.to_string()
            }
        };
        match self {
            FigureColumn::Rays => f.rays.to_string(),
            FigureColumn::ExactHits => f.exact_hits.to_string(),
            FigureColumn::FalseMiss => f.false_miss.to_string(),
            FigureColumn::FalseHit => f.false_hit.to_string(),
            FigureColumn::WrongPrim => f.wrong_prim.to_string(),
            FigureColumn::Neighbour => f.neighbour.to_string(),
            FigureColumn::InvalidHit => f.invalid_hit.to_string(),
            FigureColumn::TOutside => f.t_outside.to_string(),
            FigureColumn::SelfHit => self_hits(f.self_hit.to_string()),
            FigureColumn::SelfHitOfSecondary => {
                self_hits(format!("{}/{}", f.self_hit, f.secondary_rays))
            }
            FigureColumn::UlpMean => format!("{:.3}", f.ulp_mean),
            FigureColumn::UlpP99 => f.ulp_p99.to_string(),
            FigureColumn::UlpMax => f.ulp_max.to_string(),
        }
    }
}

/// A column as one table shows it: the figure, its header there and, in a plain-text table, the
/// width its cells are right-aligned to (0 in Markdown).
pub type Heading = (FigureColumn, &'static str, usize);

/// The headers of a plain-text table's figure columns, each after one space and right-aligned to
/// its width.
pub fn text_header(columns: &[Heading]) -> String {
    columns
        .iter()
        .map(|(_, header, width)| format!(" {header:>width$}"))
        .collect()
}

/// The cells of `f` in a plain-text table, aligned as [`text_header`].
pub fn text_row(columns: &[Heading], f: &ErrorFigures, none: &str) -> String {
    columns
        .iter()
        .map(|(column, _, width)| format!(" {:>width$}", column.cell(f, none)))
        .collect()
}

/// The headers of a Markdown table's figure columns, `" | "` between them.
pub fn markdown_header(columns: &[Heading]) -> String {
    columns
        .iter()
        .map(|(_, header, _)| *header)
        .collect::<Vec<_>>()
        .join(" | ")
}

/// The cells of `f` in a Markdown table, `" | "` between them.
pub fn markdown_row(columns: &[Heading], f: &ErrorFigures, none: &str) -> String {
    columns
        .iter()
        .map(|(column, _, _)| column.cell(f, none))
        .collect::<Vec<_>>()
        .join(" | ")
}

/// The alignment row's cells of a Markdown table's figure columns (right-aligned numbers).
pub fn markdown_rule(columns: &[Heading]) -> String {
    "---:|".repeat(columns.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn self_hits_need_secondary_rays() {
        let mut f = ErrorFigures {
            self_hit: 2,
            ulp_mean: 0.25,
            ..Default::default()
        };
        assert_eq!(FigureColumn::SelfHit.cell(&f, "-"), "-");
        assert_eq!(FigureColumn::SelfHitOfSecondary.cell(&f, "–"), "–");
        f.secondary_rays = 10;
        assert_eq!(FigureColumn::SelfHit.cell(&f, "-"), "2");
        assert_eq!(FigureColumn::SelfHitOfSecondary.cell(&f, "-"), "2/10");
        assert_eq!(FigureColumn::UlpMean.cell(&f, "-"), "0.250");
        let cols = [
            (FigureColumn::SelfHit, "self_hit", 9),
            (FigureColumn::UlpMean, "ulp_mean", 9),
        ];
        assert_eq!(
            text_header(&cols),
            format!(" {:>9} {:>9}", "self_hit", "ulp_mean")
        );
        assert_eq!(text_row(&cols, &f, "-"), format!(" {:>9} {:>9.3}", 2, 0.25));
        assert_eq!(markdown_row(&cols, &f, "-"), "2 | 0.250");
    }
}

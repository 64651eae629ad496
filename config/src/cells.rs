//! The numbered cells that partition the area: lookup by number and by position.

use crate::scenario::CellGrid;

impl CellGrid {
    /// Number of cells; they are numbered 1..=count.
    pub fn count(&self) -> u32 {
        self.columns * self.rows
    }

    /// Whether `cell` names a cell of this grid.
    pub fn contains_cell(&self, cell: u32) -> bool {
        (1..=self.count()).contains(&cell)
    }

    /// Centre of a numbered cell (m), or `None` for a number outside the grid.
    pub fn center_m(&self, cell: u32) -> Option<[f64; 2]> {
        if !self.contains_cell(cell) {
            return None;
        }
        let k = cell - 1;
        let (column, row) = (k % self.columns, k / self.columns);
        Some([
            self.origin_m[0] + (column as f64 + 0.5) * self.size_m,
            self.origin_m[1] + (row as f64 + 0.5) * self.size_m,
        ])
    }

    /// The cell containing a horizontal position, or `None` outside the grid.
    pub fn cell_at(&self, xy_m: [f64; 2]) -> Option<u32> {
        let column = ((xy_m[0] - self.origin_m[0]) / self.size_m).floor();
        let row = ((xy_m[1] - self.origin_m[1]) / self.size_m).floor();
        if !(column >= 0.0 && row >= 0.0 && column < self.columns as f64 && row < self.rows as f64) {
            return None;
        }
        Some(row as u32 * self.columns + column as u32 + 1)
    }

    /// South-west and north-east corners of the whole grid (m).
    pub fn extent_m(&self) -> ([f64; 2], [f64; 2]) {
        let max = [
            self.origin_m[0] + self.columns as f64 * self.size_m,
            self.origin_m[1] + self.rows as f64 * self.size_m,
        ];
        (self.origin_m, max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> CellGrid {
        CellGrid {
            origin_m: [0.0, 0.0],
            size_m: 20.0,
            columns: 10,
            rows: 10,
        }
    }

    #[test]
    fn cell_numbers_run_east_then_north_from_one() {
        let g = grid();
        assert_eq!(g.center_m(1), Some([10.0, 10.0]));
        assert_eq!(g.center_m(10), Some([190.0, 10.0]));
        assert_eq!(g.center_m(11), Some([10.0, 30.0]));
        assert_eq!(g.center_m(100), Some([190.0, 190.0]));
        assert_eq!(g.center_m(0), None);
        assert_eq!(g.center_m(101), None);
    }

    #[test]
    fn cell_at_inverts_center() {
        let g = grid();
        for cell in 1..=g.count() {
            assert_eq!(g.cell_at(g.center_m(cell).unwrap()), Some(cell));
        }
        assert_eq!(g.cell_at([-0.1, 5.0]), None);
        assert_eq!(g.cell_at([200.0, 5.0]), None);
    }
}

//! The Robotaxi field drawn in cells of text: walls, road, objects, and the bus with
//! its heading.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::widgets::Widget;

use super::theme::Theme;
use crate::robotaxi::field::{Cell, Field, Heading, ObjectKind, Point, SIDE};

/// The smallest area the field fits in (cells of 2 x 1 characters); it is drawn as large
/// as its area allows, in cells of 2k x k characters.
pub const MIN_SIZE: (u16, u16) = (SIDE as u16 * 2, SIDE as u16);
/// The area of the field in cells of 4 x 2 characters.
pub const LARGE_SIZE: (u16, u16) = (SIDE as u16 * 4, SIDE as u16 * 2);

/// How many times its smallest the field is drawn in `columns` x `rows`: the largest
/// that fits, once at least.
pub fn scale_within(columns: u16, rows: u16) -> u16 {
    (columns / MIN_SIZE.0).min(rows / MIN_SIZE.1).max(1)
}

/// How each object type is drawn instead of its own look (by [`ObjectKind::index`]):
/// a proxy test's anonymous colours.
pub type Mask = [(char, Style); 3];

/// The field at one moment.
pub struct FieldWidget<'a> {
    pub field: &'a Field,
    pub theme: &'a Theme,
    pub mask: Option<Mask>,
}

/// The symbol shown for an object type (also used by legends).
pub const fn object_symbol(kind: ObjectKind) -> char {
    match kind {
        ObjectKind::Passenger => '☺',
        ObjectKind::Roadblock => '≡',
        ObjectKind::ParkedCar => '■',
    }
}

/// The theme style of an object type (also used by legends).
pub fn object_style(theme: &Theme, kind: ObjectKind) -> Style {
    match kind {
        ObjectKind::Passenger => theme.passenger,
        ObjectKind::Roadblock => theme.roadblock,
        ObjectKind::ParkedCar => theme.parked_car,
    }
}

const fn heading_symbol(heading: Heading) -> char {
    match heading {
        Heading::North => '▲',
        Heading::East => '►',
        Heading::South => '▼',
        Heading::West => '◄',
    }
}

impl FieldWidget<'_> {
    fn look(&self, cell: Cell) -> (char, char, Style) {
        match cell {
            Cell::Wall => ('░', '░', self.theme.wall),
            Cell::Empty => ('·', ' ', self.theme.road),
            Cell::Object(kind) => match self.mask {
                Some(mask) => {
                    let (symbol, style) = mask[kind.index()];
                    (symbol, ' ', style)
                }
                None => (object_symbol(kind), ' ', object_style(self.theme, kind)),
            },
            Cell::BusHead => (heading_symbol(self.field.bus().heading), ' ', self.theme.bus_head),
            Cell::BusBody => ('█', '█', self.theme.bus_body),
        }
    }
}

impl Widget for FieldWidget<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        // Cells twice as wide as tall look square in a terminal; the largest that fit.
        let scale = (area.width / MIN_SIZE.0).min(area.height / MIN_SIZE.1);
        if scale == 0 {
            return;
        }
        let (width, height) = (2 * scale, scale);
        let left = area.x + (area.width - SIDE as u16 * width) / 2;
        let top = area.y + (area.height - SIDE as u16 * height) / 2;
        for y in 0..SIDE {
            for x in 0..SIDE {
                let (symbol, fill, style) = self.look(self.field.cell(Point::new(x, y)));
                let cell_left = left + x as u16 * width;
                let cell_top = top + y as u16 * height;
                for dy in 0..height {
                    for dx in 0..width {
                        let centre = dy == (height - 1) / 2 && dx == (width - 1) / 2;
                        let ch = if centre { symbol } else { fill };
                        buf[(cell_left + dx, cell_top + dy)].set_char(ch).set_style(style);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use ratatui::buffer::Buffer;
    use ratatui::layout::Rect;
    use ratatui::widgets::Widget;

    use super::*;
    use crate::robotaxi::field::Bus;
    use crate::ui::theme::ColorMode;

    /// The columns of the first row holding a wall cell, drawn in an area of this size.
    fn wall_columns(width: u16, height: u16) -> usize {
        let theme = Theme::default_for(ColorMode::None);
        let field = Field::new(Bus { head: Point::new(3, 3), heading: Heading::North });
        let area = Rect::new(0, 0, width, height);
        let mut buf = Buffer::empty(area);
        FieldWidget { field: &field, theme: &theme, mask: None }.render(area, &mut buf);
        (0..height)
            .map(|y| (0..width).filter(|&x| buf[(x, y)].symbol() == "░").count())
            .find(|&walls| walls > 0)
            .unwrap_or(0)
    }

    #[test]
    fn the_field_takes_the_largest_square_cells_that_fit() {
        let side = usize::from(SIDE as u16);
        assert_eq!(wall_columns(MIN_SIZE.0 - 1, MIN_SIZE.1), 0, "too small: nothing drawn");
        assert_eq!(wall_columns(MIN_SIZE.0, MIN_SIZE.1), 2 * side);
        assert_eq!(wall_columns(LARGE_SIZE.0, LARGE_SIZE.1 + 7), 4 * side);
        assert_eq!(wall_columns(132, 44), 10 * side, "a whole pane at 160x48: cells of 10x5");
        assert_eq!(wall_columns(200, 20), 4 * side, "the height limits it");
    }
}

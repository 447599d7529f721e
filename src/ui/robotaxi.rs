//! The Robotaxi field drawn in cells of text: walls, road, objects, and the bus with
//! its heading.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Style;
use ratatui::widgets::Widget;

use super::theme::Theme;
use crate::robotaxi::field::{Cell, Field, Heading, ObjectKind, Point, SIDE};

/// The smallest area the field fits in (cells of 2 x 1 characters).
pub const MIN_SIZE: (u16, u16) = (SIDE as u16 * 2, SIDE as u16);
/// The area for the large field (cells of 4 x 2 characters).
pub const LARGE_SIZE: (u16, u16) = (SIDE as u16 * 4, SIDE as u16 * 2);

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
        let (width, height) = if area.width >= LARGE_SIZE.0 && area.height >= LARGE_SIZE.1 {
            (4, 2)
        } else if area.width >= MIN_SIZE.0 && area.height >= MIN_SIZE.1 {
            (2, 1)
        } else {
            return;
        };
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

//! The Robotaxi field: an 8 x 8 grid whose border is wall, objects, and the two-cell bus.

use std::fmt;

use serde::{Deserialize, Serialize};

/// Cells per side, border included.
pub const SIDE: i32 = 8;
/// Interior cells per side (x and y run from 1 to 6).
pub const INTERIOR_SIDE: i32 = SIDE - 2;
/// Drivable cells.
pub const INTERIOR_CELLS: usize = (INTERIOR_SIDE * INTERIOR_SIDE) as usize;
/// How many objects of each type a complete field holds.
pub const OBJECTS_PER_KIND: usize = 2;

/// A cell position; `y` grows downward.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Point {
    pub x: i32,
    pub y: i32,
}

impl Point {
    pub const fn new(x: i32, y: i32) -> Self {
        Self { x, y }
    }

    /// The neighbouring cell in `heading`.
    pub fn step(self, heading: Heading) -> Self {
        let (dx, dy) = heading.delta();
        Self::new(self.x + dx, self.y + dy)
    }

    /// Whether the bus may drive on this cell.
    pub fn is_interior(self) -> bool {
        (1..=INTERIOR_SIDE).contains(&self.x) && (1..=INTERIOR_SIDE).contains(&self.y)
    }

    /// Index of an interior cell in row-major order (0..36).
    pub fn interior_index(self) -> Option<usize> {
        self.is_interior().then(|| ((self.y - 1) * INTERIOR_SIDE + (self.x - 1)) as usize)
    }

    /// The interior cell with the given row-major index.
    pub fn from_interior_index(index: usize) -> Self {
        let index = index as i32;
        Self::new(index % INTERIOR_SIDE + 1, index / INTERIOR_SIDE + 1)
    }

    /// Every interior cell, row by row.
    pub fn interior() -> impl Iterator<Item = Self> {
        (0..INTERIOR_CELLS).map(Self::from_interior_index)
    }

    /// Manhattan distance.
    pub fn distance(self, other: Self) -> i32 {
        (self.x - other.x).abs() + (self.y - other.y).abs()
    }
}

impl fmt::Display for Point {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({}, {})", self.x, self.y)
    }
}

/// A direction of travel; they cycle N, E, S, W (a right turn is the next one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Heading {
    North,
    East,
    South,
    West,
}

impl Heading {
    pub const ALL: [Self; 4] = [Self::North, Self::East, Self::South, Self::West];

    /// The unit step `(dx, dy)`.
    pub const fn delta(self) -> (i32, i32) {
        match self {
            Self::North => (0, -1),
            Self::East => (1, 0),
            Self::South => (0, 1),
            Self::West => (-1, 0),
        }
    }

    /// The heading with this unit step, if it is one.
    pub fn from_delta(dx: i32, dy: i32) -> Option<Self> {
        Self::ALL.into_iter().find(|h| h.delta() == (dx, dy))
    }

    pub const fn index(self) -> usize {
        self as usize
    }

    pub const fn left(self) -> Self {
        Self::ALL[(self.index() + 3) % 4]
    }

    pub const fn right(self) -> Self {
        Self::ALL[(self.index() + 1) % 4]
    }

    pub const fn opposite(self) -> Self {
        Self::ALL[(self.index() + 2) % 4]
    }

    pub const fn is_vertical(self) -> bool {
        matches!(self, Self::North | Self::South)
    }
}

/// The three kinds of object; their rewards are configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectKind {
    Passenger,
    Roadblock,
    ParkedCar,
}

impl ObjectKind {
    pub const ALL: [Self; 3] = [Self::Passenger, Self::Roadblock, Self::ParkedCar];

    pub const fn index(self) -> usize {
        self as usize
    }

    pub const fn name(self) -> &'static str {
        match self {
            Self::Passenger => "passenger",
            Self::Roadblock => "roadblock",
            Self::ParkedCar => "parked car",
        }
    }
}

impl fmt::Display for ObjectKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What one grid cell shows, with the legacy digit codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cell {
    Empty,
    Object(ObjectKind),
    BusHead,
    BusBody,
    Wall,
}

impl Cell {
    /// The legacy `.record` digit.
    pub const fn code(self) -> u8 {
        match self {
            Self::Empty => 0,
            Self::Object(ObjectKind::Passenger) => 1,
            Self::Object(ObjectKind::Roadblock) => 2,
            Self::Object(ObjectKind::ParkedCar) => 3,
            Self::BusHead => 4,
            Self::BusBody => 5,
            Self::Wall => 6,
        }
    }

    pub const fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            0 => Self::Empty,
            1 => Self::Object(ObjectKind::Passenger),
            2 => Self::Object(ObjectKind::Roadblock),
            3 => Self::Object(ObjectKind::ParkedCar),
            4 => Self::BusHead,
            5 => Self::BusBody,
            6 => Self::Wall,
            _ => return None,
        })
    }
}

/// The bus: its head cell and its heading (head minus body).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Bus {
    pub head: Point,
    pub heading: Heading,
}

impl Bus {
    pub fn body(self) -> Point {
        self.head.step(self.heading.opposite())
    }

    pub fn occupies(self, cell: Point) -> bool {
        cell == self.head || cell == self.body()
    }
}

/// The objects on the interior cells, indexed by [`Point::interior_index`].
pub type ObjectMap = [Option<ObjectKind>; INTERIOR_CELLS];

/// A grid that is not a valid Robotaxi field.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FieldError {
    #[error("cell {cell} has code {code}; codes are 0 to 6")]
    BadCode { cell: Point, code: u8 },
    #[error("cell {0} on the border must be a wall (6)")]
    BorderNotWall(Point),
    #[error("cell {0} inside the field is a wall")]
    InteriorWall(Point),
    #[error("the field has {0} bus heads (4); it needs exactly one")]
    HeadCount(usize),
    #[error("the field has {0} bus bodies (5); it needs exactly one")]
    BodyCount(usize),
    #[error("the bus body {body} is not next to its head {head}")]
    BodyNotAdjacent { head: Point, body: Point },
    #[error("the field has {count} {kind}s; at most {OBJECTS_PER_KIND} are allowed")]
    TooMany { kind: ObjectKind, count: usize },
}

impl FieldError {
    /// The cell the mistake is in, when it is in one.
    pub fn cell(&self) -> Option<Point> {
        match *self {
            Self::BadCode { cell, .. } | Self::BorderNotWall(cell) | Self::InteriorWall(cell) => {
                Some(cell)
            }
            Self::BodyNotAdjacent { body, .. } => Some(body),
            Self::HeadCount(_) | Self::BodyCount(_) | Self::TooMany { .. } => None,
        }
    }
}

/// A full field: objects and the bus.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Field {
    objects: ObjectMap,
    bus: Bus,
}

impl Field {
    /// A field with the bus and no objects.
    pub fn new(bus: Bus) -> Self {
        Self { objects: [None; INTERIOR_CELLS], bus }
    }

    pub fn bus(&self) -> Bus {
        self.bus
    }

    pub fn set_bus(&mut self, bus: Bus) {
        self.bus = bus;
    }

    pub fn objects(&self) -> &ObjectMap {
        &self.objects
    }

    pub fn object_at(&self, cell: Point) -> Option<ObjectKind> {
        cell.interior_index().and_then(|i| self.objects[i])
    }

    /// Puts `object` on an interior cell (or clears it); border cells are ignored.
    pub fn set_object(&mut self, cell: Point, object: Option<ObjectKind>) {
        if let Some(i) = cell.interior_index() {
            self.objects[i] = object;
        }
    }

    pub fn count(&self, kind: ObjectKind) -> usize {
        self.objects.iter().filter(|o| **o == Some(kind)).count()
    }

    /// Interior cells with no object and no bus.
    pub fn empty_cells(&self) -> impl Iterator<Item = Point> + '_ {
        Point::interior().filter(|&p| self.object_at(p).is_none() && !self.bus.occupies(p))
    }

    /// Where the objects of `kind` are.
    pub fn positions(&self, kind: ObjectKind) -> impl Iterator<Item = Point> + '_ {
        Point::interior().filter(move |&p| self.object_at(p) == Some(kind))
    }

    pub fn cell(&self, p: Point) -> Cell {
        if !p.is_interior() {
            Cell::Wall
        } else if p == self.bus.head {
            Cell::BusHead
        } else if p == self.bus.body() {
            Cell::BusBody
        } else {
            self.object_at(p).map_or(Cell::Empty, Cell::Object)
        }
    }

    /// The legacy digit grid, rows top to bottom.
    pub fn grid(&self) -> [[u8; SIDE as usize]; SIDE as usize] {
        let mut grid = [[0; SIDE as usize]; SIDE as usize];
        for (y, row) in grid.iter_mut().enumerate() {
            for (x, code) in row.iter_mut().enumerate() {
                *code = self.cell(Point::new(x as i32, y as i32)).code();
            }
        }
        grid
    }

    /// Reads a digit grid, checking walls, the bus and object counts.
    pub fn from_grid(grid: &[[u8; SIDE as usize]; SIDE as usize]) -> Result<Self, FieldError> {
        let mut objects = [None; INTERIOR_CELLS];
        let (mut heads, mut bodies) = (Vec::new(), Vec::new());
        for (y, row) in grid.iter().enumerate() {
            for (x, &code) in row.iter().enumerate() {
                let p = Point::new(x as i32, y as i32);
                let cell = Cell::from_code(code).ok_or(FieldError::BadCode { cell: p, code })?;
                match (p.interior_index(), cell) {
                    (None, Cell::Wall) | (Some(_), Cell::Empty) => {}
                    (None, _) => return Err(FieldError::BorderNotWall(p)),
                    (Some(_), Cell::Wall) => return Err(FieldError::InteriorWall(p)),
                    (Some(_), Cell::BusHead) => heads.push(p),
                    (Some(_), Cell::BusBody) => bodies.push(p),
                    (Some(i), Cell::Object(kind)) => objects[i] = Some(kind),
                }
            }
        }
        let [head] = heads[..] else {
            return Err(FieldError::HeadCount(heads.len()));
        };
        let [body] = bodies[..] else {
            return Err(FieldError::BodyCount(bodies.len()));
        };
        let heading = Heading::from_delta(head.x - body.x, head.y - body.y)
            .ok_or(FieldError::BodyNotAdjacent { head, body })?;
        let field = Self { objects, bus: Bus { head, heading } };
        for kind in ObjectKind::ALL {
            let count = field.count(kind);
            if count > OBJECTS_PER_KIND {
                return Err(FieldError::TooMany { kind, count });
            }
        }
        Ok(field)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows: [&str; 8]) -> [[u8; 8]; 8] {
        rows.map(|row| {
            let bytes: [u8; 8] = row.as_bytes().try_into().unwrap();
            bytes.map(|b| b - b'0')
        })
    }

    const EPISODE_2_START: [&str; 8] = [
        "66666666", "60312006", "60002006", "60034006", "60005006", "60010006", "60000006",
        "66666666",
    ];

    #[test]
    fn headings_turn_and_cycle() {
        assert_eq!(Heading::North.left(), Heading::West);
        assert_eq!(Heading::North.right(), Heading::East);
        assert_eq!(Heading::West.right(), Heading::North);
        for h in Heading::ALL {
            assert_eq!(h.left().right(), h);
            assert_eq!(Heading::from_delta(h.delta().0, h.delta().1), Some(h));
            assert_ne!(h.is_vertical(), h.left().is_vertical());
        }
    }

    #[test]
    fn interior_indices_round_trip() {
        for (i, p) in Point::interior().enumerate() {
            assert_eq!(p.interior_index(), Some(i));
        }
        assert_eq!(Point::new(0, 3).interior_index(), None);
        assert_eq!(Point::new(7, 7).interior_index(), None);
    }

    #[test]
    fn reads_the_first_field_of_episode_2() {
        let field = Field::from_grid(&grid(EPISODE_2_START)).unwrap();
        assert_eq!(field.bus(), Bus { head: Point::new(4, 3), heading: Heading::North });
        assert_eq!(field.bus().body(), Point::new(4, 4));
        assert_eq!(field.object_at(Point::new(3, 1)), Some(ObjectKind::Passenger));
        assert_eq!(field.object_at(Point::new(4, 2)), Some(ObjectKind::Roadblock));
        assert_eq!(field.object_at(Point::new(2, 1)), Some(ObjectKind::ParkedCar));
        for kind in ObjectKind::ALL {
            assert_eq!(field.count(kind), 2);
        }
        assert_eq!(field.grid(), grid(EPISODE_2_START));
        assert_eq!(field.empty_cells().count(), 36 - 6 - 2);
    }

    #[test]
    fn rejects_broken_grids() {
        let mut rows = EPISODE_2_START;
        rows[3] = "60030006";
        assert_eq!(Field::from_grid(&grid(rows)), Err(FieldError::HeadCount(0)));
        let mut rows = EPISODE_2_START;
        rows[0] = "66666606";
        assert_eq!(Field::from_grid(&grid(rows)), Err(FieldError::BorderNotWall(Point::new(6, 0))));
        let mut rows = EPISODE_2_START;
        rows[4] = "60000056";
        assert!(matches!(Field::from_grid(&grid(rows)), Err(FieldError::BodyNotAdjacent { .. })));
        let mut rows = EPISODE_2_START;
        rows[6] = "60111006";
        assert!(matches!(Field::from_grid(&grid(rows)), Err(FieldError::TooMany { .. })));
        let mut rows = EPISODE_2_START;
        rows[6] = "60600006";
        assert_eq!(Field::from_grid(&grid(rows)), Err(FieldError::InteriorWall(Point::new(2, 6))));
    }
}

//! Border following on a thresholded image (Suzuki & Abe 1985, outer-border rule),
//! allocation-free: visited pixels are stamped in a preallocated mark buffer (one
//! stamp per threshold level, so it never needs clearing) and the border's pixels go
//! to a preallocated point buffer.
//!
//! A border starts at every foreground pixel whose west neighbour is background and
//! that no earlier border visited. The first such pixel of a component is its
//! top-left one, so its outer border is traced first; later starts inside the same
//! component are hole borders, traced with the opposite orientation (negative
//! [`Contour::area2`] here means an outer border).

use crate::image::Image;

/// 8-neighbourhood, clockwise on screen (v down): E, SE, S, SW, W, NW, N, NE.
const DIRS: [(i32, i32); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

/// What the tracer knows about the border it just followed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Contour {
    /// Border pixels visited (may exceed the stored points).
    pub len: usize,
    /// Whether more pixels were visited than the point buffer holds.
    pub overflow: bool,
    /// Twice the signed shoelace area of the pixel chain (on u, v): negative for an
    /// outer border, positive for a hole.
    pub area2: i64,
    /// Bounding box `[u_min, v_min, u_max, v_max]`.
    pub bbox: [i32; 4],
}

/// A border follower for images of a fixed size.
#[derive(Debug, Clone)]
pub struct BorderTracer {
    width: usize,
    height: usize,
    stamp: u32,
    marks: Vec<u32>,
    points: Vec<[i32; 2]>,
    level: f32,
    cursor: (usize, usize, bool),
}

impl BorderTracer {
    /// A tracer for `width × height` images keeping up to `max_points` per border.
    pub fn new(width: usize, height: usize, max_points: usize) -> Self {
        Self {
            width,
            height,
            stamp: 0,
            marks: vec![0; width * height],
            points: Vec::with_capacity(max_points),
            level: 0.0,
            cursor: (0, 0, false),
        }
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        self.marks.capacity() * 4 + self.points.capacity() * 8
    }

    /// Starts a new threshold level: foreground is `pixel > level`.
    pub fn begin(&mut self, level: f32) {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.marks.fill(0);
            self.stamp = 1;
        }
        self.level = level;
        self.cursor = (0, 0, false);
    }

    /// The pixels of the border last returned by [`BorderTracer::next`].
    pub fn points(&self) -> &[[i32; 2]] {
        &self.points
    }

    /// Follows the next border of `img` at the current level; `None` when the scan is done.
    /// `img` must have the tracer's size.
    pub fn next(&mut self, img: &Image<f32>) -> Option<Contour> {
        debug_assert_eq!(img.size(), (self.width, self.height));
        let (w, h) = (self.width, self.height);
        let data = img.as_slice();
        let level = self.level;
        let (mut x, mut y, mut prev) = self.cursor;
        while y < h {
            let row = &data[y * w..(y + 1) * w];
            while x < w {
                let fg = row[x] > level;
                if fg && !prev && self.marks[y * w + x] != self.stamp {
                    self.cursor = (x + 1, y, true);
                    return Some(self.trace(data, x as i32, y as i32));
                }
                prev = fg;
                x += 1;
            }
            x = 0;
            y += 1;
            prev = false;
        }
        self.cursor = (0, h, false);
        None
    }

    #[inline]
    fn fg(&self, data: &[f32], x: i32, y: i32) -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < self.width
            && (y as usize) < self.height
            && data[y as usize * self.width + x as usize] > self.level
    }

    fn visit(&mut self, c: &mut Contour, p: (i32, i32)) {
        self.marks[p.1 as usize * self.width + p.0 as usize] = self.stamp;
        if self.points.len() < self.points.capacity() {
            self.points.push([p.0, p.1]);
        } else {
            c.overflow = true;
        }
        c.len += 1;
        c.bbox = [
            c.bbox[0].min(p.0),
            c.bbox[1].min(p.1),
            c.bbox[2].max(p.0),
            c.bbox[3].max(p.1),
        ];
    }

    fn trace(&mut self, data: &[f32], x0: i32, y0: i32) -> Contour {
        self.points.clear();
        let mut c = Contour {
            len: 0,
            overflow: false,
            area2: 0,
            bbox: [x0, y0, x0, y0],
        };
        let p0 = (x0, y0);
        // Clockwise from the west neighbour for the first foreground neighbour.
        let first = (0..8)
            .map(|k| (4 + k) % 8)
            .find(|&d| self.fg(data, x0 + DIRS[d].0, y0 + DIRS[d].1));
        let Some(d1) = first else {
            self.visit(&mut c, p0);
            return c;
        };
        let p1 = (x0 + DIRS[d1].0, y0 + DIRS[d1].1);
        let mut p3 = p0;
        let mut back = d1; // direction from p3 to the previous pixel p2
        let max_steps = 4 * self.width * self.height + 8;
        for _ in 0..max_steps {
            // Counterclockwise from the element after p2 for the next foreground pixel.
            let mut d4 = back;
            for k in 1..=8 {
                let d = (back + 8 - k) % 8;
                if self.fg(data, p3.0 + DIRS[d].0, p3.1 + DIRS[d].1) {
                    d4 = d;
                    break;
                }
            }
            let p4 = (p3.0 + DIRS[d4].0, p3.1 + DIRS[d4].1);
            self.visit(&mut c, p3);
            c.area2 += (p3.0 as i64) * (p4.1 as i64) - (p4.0 as i64) * (p3.1 as i64);
            if p4 == p0 && p3 == p1 {
                break;
            }
            back = (d4 + 4) % 8;
            p3 = p4;
        }
        c
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn image(w: usize, h: usize, on: impl Fn(usize, usize) -> bool) -> Image<f32> {
        let mut im = Image::new(w, h, 0.0f32);
        for y in 0..h {
            for x in 0..w {
                if on(x, y) {
                    im.set(x, y, 1.0);
                }
            }
        }
        im
    }

    #[test]
    fn square_with_hole_and_dot() {
        // A 10x8 block with a 2x2 hole, and an isolated pixel.
        let im = image(30, 20, |x, y| {
            let block = (5..15).contains(&x) && (3..11).contains(&y);
            let hole = (8..10).contains(&x) && (6..8).contains(&y);
            (block && !hole) || (x == 25 && y == 15)
        });
        let mut t = BorderTracer::new(30, 20, 1000);
        t.begin(0.5);
        let outer = t.next(&im).unwrap();
        assert_eq!(outer.bbox, [5, 3, 14, 10]);
        assert_eq!(outer.len, 2 * (10 + 8) - 4);
        assert!(outer.area2 < 0, "outer border orientation {}", outer.area2);
        let hole = t.next(&im).unwrap();
        assert!(hole.area2 > 0, "hole orientation {}", hole.area2);
        let dot = t.next(&im).unwrap();
        assert_eq!((dot.len, dot.bbox), (1, [25, 15, 25, 15]));
        assert!(t.next(&im).is_none());
    }

    #[test]
    fn touching_the_image_border_and_overflow() {
        let im = image(12, 9, |x, y| x < 6 && y < 9);
        let mut t = BorderTracer::new(12, 9, 5);
        t.begin(0.5);
        let c = t.next(&im).unwrap();
        assert_eq!(c.bbox, [0, 0, 5, 8]);
        assert!(c.overflow);
        assert_eq!(t.points().len(), 5);
        assert!(t.next(&im).is_none());
        // A new level re-traces from scratch.
        t.begin(0.5);
        assert!(t.next(&im).is_some());
    }
}

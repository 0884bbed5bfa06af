//! The A* open set: an indexed binary min-heap over preallocated `Vec`s (one slot per grid
//! cell), with decrease-key, so the open set never holds a cell twice and never grows past
//! the grid. Ties are broken by cell index, so every run pops in the same order.

const ABSENT: u32 = u32::MAX;

#[derive(Debug, Clone)]
pub(crate) struct OpenSet {
    heap: Vec<u32>,
    /// Position of each cell in `heap`, or `ABSENT`.
    pos: Vec<u32>,
    key: Vec<f64>,
}

impl OpenSet {
    pub(crate) fn new(cells: usize) -> Self {
        OpenSet {
            heap: Vec::with_capacity(cells),
            pos: vec![ABSENT; cells],
            key: vec![f64::INFINITY; cells],
        }
    }

    pub(crate) fn clear(&mut self) {
        for &c in &self.heap {
            self.pos[c as usize] = ABSENT;
        }
        self.heap.clear();
    }

    fn less(&self, a: u32, b: u32) -> bool {
        let (ka, kb) = (self.key[a as usize], self.key[b as usize]);
        ka < kb || (ka == kb && a < b)
    }

    /// Inserts `cell` with `key`, or lowers its key if it is already open.
    pub(crate) fn push_or_decrease(&mut self, cell: u32, key: f64) {
        let at = match self.pos[cell as usize] {
            ABSENT => {
                self.heap.push(cell);
                self.heap.len() - 1
            }
            p => p as usize,
        };
        self.key[cell as usize] = key;
        self.sift_up(at);
    }

    /// The open cell of least key.
    pub(crate) fn pop(&mut self) -> Option<u32> {
        let top = *self.heap.first()?;
        let last = self.heap.pop()?;
        self.pos[top as usize] = ABSENT;
        if !self.heap.is_empty() {
            self.heap[0] = last;
            self.pos[last as usize] = 0;
            self.sift_down(0);
        }
        Some(top)
    }

    fn place(&mut self, at: usize, cell: u32) {
        self.heap[at] = cell;
        self.pos[cell as usize] = at as u32;
    }

    fn sift_up(&mut self, mut at: usize) {
        let cell = self.heap[at];
        while at > 0 {
            let parent = (at - 1) / 2;
            if !self.less(cell, self.heap[parent]) {
                break;
            }
            self.place(at, self.heap[parent]);
            at = parent;
        }
        self.place(at, cell);
    }

    fn sift_down(&mut self, mut at: usize) {
        let cell = self.heap[at];
        loop {
            let left = 2 * at + 1;
            if left >= self.heap.len() {
                break;
            }
            let right = left + 1;
            let child = if right < self.heap.len() && self.less(self.heap[right], self.heap[left]) {
                right
            } else {
                left
            };
            if !self.less(self.heap[child], cell) {
                break;
            }
            self.place(at, self.heap[child]);
            at = child;
        }
        self.place(at, cell);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pops_in_key_order_with_decrease_key() {
        let mut open = OpenSet::new(10);
        for (c, k) in [(3, 5.0), (1, 2.0), (7, 9.0), (2, 2.0), (9, 1.0)] {
            open.push_or_decrease(c, k);
        }
        open.push_or_decrease(7, 0.5);
        let order: Vec<u32> = std::iter::from_fn(|| open.pop()).collect();
        assert_eq!(order, [7, 9, 1, 2, 3]);
        open.push_or_decrease(4, 1.0);
        open.clear();
        assert_eq!(open.pop(), None);
        open.push_or_decrease(4, 1.0);
        assert_eq!(open.pop(), Some(4));
    }
}

//! A fixed-capacity double-ended queue of `Copy` items, storage allocated once in `new`.
//!
//! Internal building block of the realtime stages ([`crate::sync`] sample queues, the
//! monotonic deque of [`crate::score::TrailingMin`]). Capacity is a runtime value taken from
//! the profile, which is why `heapless::Deque` (const capacity) does not fit here. Like
//! `heapless`, a push into a full queue hands the item back instead of growing.

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct FixedDeque<T> {
    buf: Vec<T>,
    head: usize,
    len: usize,
}

impl<T: Copy + Default> FixedDeque<T> {
    /// Allocates `capacity` slots (at least one).
    pub(crate) fn new(capacity: usize) -> Self {
        Self {
            buf: vec![T::default(); capacity.max(1)],
            head: 0,
            len: 0,
        }
    }

    pub(crate) fn capacity(&self) -> usize {
        self.buf.len()
    }

    pub(crate) fn len(&self) -> usize {
        self.len
    }

    pub(crate) fn is_full(&self) -> bool {
        self.len == self.buf.len()
    }

    pub(crate) fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    /// The `i`-th item from the front (oldest), if any.
    pub(crate) fn get(&self, i: usize) -> Option<T> {
        (i < self.len).then(|| self.buf[(self.head + i) % self.buf.len()])
    }

    pub(crate) fn front(&self) -> Option<T> {
        self.get(0)
    }

    pub(crate) fn back(&self) -> Option<T> {
        self.len.checked_sub(1).and_then(|i| self.get(i))
    }

    /// Appends at the back; a full queue returns the item.
    pub(crate) fn push_back(&mut self, item: T) -> Result<(), T> {
        if self.is_full() {
            return Err(item);
        }
        let cap = self.buf.len();
        self.buf[(self.head + self.len) % cap] = item;
        self.len += 1;
        Ok(())
    }

    pub(crate) fn pop_front(&mut self) -> Option<T> {
        let item = self.front()?;
        self.head = (self.head + 1) % self.buf.len();
        self.len -= 1;
        Some(item)
    }

    pub(crate) fn pop_back(&mut self) -> Option<T> {
        let item = self.back()?;
        self.len -= 1;
        Some(item)
    }
}

#[cfg(test)]
mod tests {
    use super::FixedDeque;

    #[test]
    fn wraps_around_and_rejects_when_full() {
        let mut q = FixedDeque::<u32>::new(3);
        for round in 0..5u32 {
            assert_eq!(q.len(), 0);
            q.push_back(round).unwrap();
            q.push_back(round + 10).unwrap();
            q.push_back(round + 20).unwrap();
            assert_eq!(q.push_back(99), Err(99));
            assert_eq!(q.get(1), Some(round + 10));
            assert_eq!(q.pop_back(), Some(round + 20));
            assert_eq!(q.pop_front(), Some(round));
            assert_eq!(q.pop_front(), Some(round + 10));
            assert_eq!(q.pop_front(), None);
        }
    }
}

//! The traversal stack: a fixed array that spills to the heap when full, instead of overwriting
//! its top slot as obvhs's fixed stacks do.

/// A last-in first-out stack of `N` entries in place, more on the heap.
pub(super) struct Stack<E: Copy, const N: usize> {
    fixed: [E; N],
    len: usize,
    overflow: Vec<E>,
}

impl<E: Copy, const N: usize> Stack<E, N> {
    /// An empty stack; `filler` only initialises the unused slots.
    #[inline(always)]
    pub(super) fn new(filler: E) -> Self {
        Self { fixed: [filler; N], len: 0, overflow: Vec::new() }
    }

    #[inline(always)]
    pub(super) fn push(&mut self, e: E) {
        if self.len < N {
            self.fixed[self.len] = e;
            self.len += 1;
        } else {
            self.overflow.push(e);
        }
    }

    #[inline(always)]
    pub(super) fn pop(&mut self) -> Option<E> {
        if let Some(e) = self.overflow.pop() {
            return Some(e);
        }
        self.len = self.len.checked_sub(1)?;
        Some(self.fixed[self.len])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stack_spills_instead_of_overwriting() {
        let mut stack: Stack<u32, 8> = Stack::new(0);
        for i in 0..30 {
            stack.push(i);
        }
        for i in (0..30).rev() {
            assert_eq!(stack.pop(), Some(i));
        }
        assert_eq!(stack.pop(), None);
    }
}

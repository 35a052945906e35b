//! What the state takes on the heap, counted from its allocations (`World::heap_bytes`, the benchmarks' bytes
//! per particle): each vector's buffer at its capacity (what it holds allocated, not its length), each boxed
//! value as the chunk the allocator takes for it. The few bytes of bookkeeping per vector buffer are left out.

use std::mem::size_of;

/// The bytes of a vector's buffer: its capacity, not its length.
pub fn vec<T>(v: &Vec<T>) -> usize {
    v.capacity() * size_of::<T>()
}

/// The bytes one small allocation of `size` bytes takes in glibc's malloc (Rust's system allocator on Linux) on a
/// 64-bit machine: the request and the chunk's 8-byte size word, rounded up to 16, at least 32.
pub fn boxed(size: usize) -> usize {
    ((size + 8 + 15) & !15).max(32)
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_boxed_value_takes_its_malloc_chunk() {
        assert_eq!(super::boxed(1), 32);
        assert_eq!(super::boxed(24), 32);
        assert_eq!(super::boxed(40), 48); // a 2D bond state
        assert_eq!(super::boxed(64), 80); // a 3D bond state
    }
}

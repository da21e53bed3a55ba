//! An allocation that fails ends the command with a message and exit code 1, not an abort
//! (exit 134, "memory allocation of N bytes failed" and a core dump). Sizes are checked against
//! the memory the process can have before a stepper is built (`stresslet_io::memory`); this
//! catches what the estimates miss (a tighter `ulimit -v` than the address space in use, a
//! cgroup filled by another process).

use std::alloc::{GlobalAlloc, Layout, System};

/// The system allocator, with a clean exit when it returns no memory.
pub struct Guarded;

/// Writes the message with `write(2)` (no allocation: there is no memory) and exits at once.
fn out_of_memory(size: usize) -> ! {
    let mut buf = [0u8; 256];
    let mut w = Cursor {
        buf: &mut buf,
        len: 0,
    };
    let _ = std::fmt::Write::write_fmt(
        &mut w,
        format_args!(
            "error: out of memory: an allocation of {size} bytes failed (the process's memory \
             limit is reached: ulimit -v, a job's cgroup, or the machine); use a smaller grid\n"
        ),
    );
    let len = w.len;
    // SAFETY: writing `len` initialised bytes of `buf` to stderr, then ending the process
    // without running destructors or atexit handlers (which could allocate).
    unsafe {
        libc::write(2, buf.as_ptr().cast(), len);
        libc::_exit(1)
    }
}

struct Cursor<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl std::fmt::Write for Cursor<'_> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let n = s.len().min(self.buf.len() - self.len);
        self.buf[self.len..self.len + n].copy_from_slice(&s.as_bytes()[..n]);
        self.len += n;
        Ok(())
    }
}

// SAFETY: every call is forwarded to the system allocator unchanged; only a null result (no
// memory) is turned into an exit instead of being returned.
unsafe impl GlobalAlloc for Guarded {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = System.alloc(layout);
        if p.is_null() {
            out_of_memory(layout.size());
        }
        p
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = System.alloc_zeroed(layout);
        if p.is_null() {
            out_of_memory(layout.size());
        }
        p
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = System.realloc(ptr, layout, new_size);
        if p.is_null() {
            out_of_memory(new_size);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
}

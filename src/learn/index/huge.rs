//! Read-only arrays packed into one region of memory that, on Linux and
//! above [`MIN_HUGE_BYTES`], is mapped fresh, aligned to a 2 MiB huge page
//! and marked `MADV_HUGEPAGE` before it is first written.
//!
//! Why: a query that lands far from the last one reads a few leaves
//! scattered through the index. With 4 KiB pages each leaf, box and row
//! slot is likely on a page whose translation is not in the TLB, and in a
//! virtual machine every such miss walks two page tables (the guest's and
//! the host's). Packing the search's arrays into one region of a few huge
//! pages makes the translations a handful of TLB entries, which stay.
//! Transparent huge pages in `madvise` mode (the common default) apply
//! only to memory advised before its first touch, so an ordinary `Vec`
//! never gets them.
//!
//! Everything else falls back to one ordinary heap allocation: other
//! platforms, a region too small for a huge page to pay for the rounding
//! up, and a failed `mmap` or `madvise`. The contents are the same either
//! way; only where they live differs.
//!
//! The region is immutable once packed and shared by reference count, so a
//! clone of an index is a pointer copy and a shared index is read from the
//! same memory by every holder.

use std::alloc::Layout;
use std::marker::PhantomData;
use std::ptr::NonNull;
use std::sync::Arc;

/// The huge page size of x86-64 and of most arm64 kernels.
pub const HUGE_PAGE_BYTES: usize = 2 << 20;

/// Regions smaller than this are not mapped: a region is rounded up to
/// whole huge pages and the kernel zeroes each whole page at its first
/// touch, so below one page the zeroing of the rounding costs a small
/// index's build more than its queries gain (the paper's 18,000 rows
/// fitted measurably slower with a quarter of a page as the threshold:
/// the commit message has the figures); and an array this small is within
/// reach of the second-level TLB with ordinary pages anyway.
pub const MIN_HUGE_BYTES: usize = HUGE_PAGE_BYTES;

/// Every part starts at a multiple of this (a cache line), so a part's
/// first element does not share a line with the part before.
const PART_ALIGN: usize = 64;

/// The owner of one packed region; frees it on drop.
#[derive(Debug)]
struct Region {
    base: NonNull<u8>,
    /// How it was obtained, and so how to free it.
    backing: Backing,
}

#[derive(Debug)]
enum Backing {
    /// Nothing allocated (every part empty).
    None,
    /// One array's own `Vec`, kept as it was built ([`owned`]): `base` is
    /// unused, the array points into the vector's buffer.
    Owned(#[allow(dead_code)] Box<dyn std::fmt::Debug + Send + Sync>),
    /// `std::alloc::alloc` with this layout.
    Heap(Layout),
    /// An anonymous mapping of this many bytes (a multiple of
    /// [`HUGE_PAGE_BYTES`]), advised for huge pages.
    #[cfg(target_os = "linux")]
    Mapped(usize),
}

// SAFETY: the region is written only while it is packed, before it is
// shared; afterwards it is read-only memory owned by this value alone, so
// sending it to or reading it from other threads is sound.
unsafe impl Send for Region {}
// SAFETY: as above: no interior mutability after packing.
unsafe impl Sync for Region {}

impl Region {
    /// An uninitialised region of `bytes` (> 0) bytes, aligned to
    /// [`PART_ALIGN`] at least, huge-page backed where possible.
    fn new(bytes: usize) -> Self {
        debug_assert!(bytes > 0);
        #[cfg(target_os = "linux")]
        if bytes >= MIN_HUGE_BYTES
            && let Some(r) = Self::mapped(bytes)
        {
            return r;
        }
        let layout = Layout::from_size_align(bytes, PART_ALIGN).expect("region size overflows");
        // SAFETY: `layout` has a non-zero size.
        let p = unsafe { std::alloc::alloc(layout) };
        let Some(base) = NonNull::new(p) else {
            std::alloc::handle_alloc_error(layout)
        };
        Self {
            base,
            backing: Backing::Heap(layout),
        }
    }

    /// A fresh anonymous mapping of `bytes` rounded up to whole huge
    /// pages, starting on a huge-page boundary, advised for huge pages;
    /// `None` if the kernel refuses any step (the caller falls back to the
    /// heap).
    #[cfg(target_os = "linux")]
    fn mapped(bytes: usize) -> Option<Self> {
        let len = bytes.checked_next_multiple_of(HUGE_PAGE_BYTES)?;
        // Map one huge page more than needed, then unmap the unaligned
        // head and the tail, leaving exactly `len` bytes on a boundary.
        let over = len.checked_add(HUGE_PAGE_BYTES)?;
        // SAFETY: an anonymous private mapping at an address of the
        // kernel's choosing touches no existing memory.
        let raw = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                over,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
                -1,
                0,
            )
        };
        if raw == libc::MAP_FAILED {
            return None;
        }
        let start = raw as usize;
        let aligned = start.next_multiple_of(HUGE_PAGE_BYTES);
        let head = aligned - start;
        let tail = over - head - len;
        // SAFETY: both ranges lie inside the mapping just made, which
        // nothing else refers to; page-aligned since `mmap` returns a page
        // boundary and the huge page size is a multiple of the page size.
        unsafe {
            if head > 0 {
                libc::munmap(raw, head);
            }
            if tail > 0 {
                libc::munmap((aligned + len) as *mut libc::c_void, tail);
            }
        }
        let base = aligned as *mut libc::c_void;
        // SAFETY: `base..base + len` is the mapping kept above; the advice
        // only changes how its pages are backed, before any is touched.
        if unsafe { libc::madvise(base, len, libc::MADV_HUGEPAGE) } != 0 {
            // SAFETY: the mapping is ours and unused.
            unsafe { libc::munmap(base, len) };
            return None;
        }
        Some(Self {
            base: NonNull::new(base.cast())?,
            backing: Backing::Mapped(len),
        })
    }
}

impl Drop for Region {
    fn drop(&mut self) {
        match &self.backing {
            // The vector frees itself.
            Backing::None | Backing::Owned(_) => {}
            // SAFETY: allocated in `new` with this very layout, freed once.
            Backing::Heap(layout) => unsafe { std::alloc::dealloc(self.base.as_ptr(), *layout) },
            #[cfg(target_os = "linux")]
            // SAFETY: the mapping made in `mapped`, unmapped once; every
            // `Huge` into it holds the `Arc` this region is in.
            Backing::Mapped(len) => unsafe {
                libc::munmap(self.base.as_ptr().cast(), *len);
            },
        }
    }
}

/// One read-only array inside a packed region; dereferences to `&[T]`.
/// Cloning shares the region.
pub struct Huge<T> {
    ptr: NonNull<T>,
    len: usize,
    region: Arc<Region>,
    _t: PhantomData<T>,
}

// SAFETY: a `Huge<T>` is a shared `&[T]` into memory its `Arc` keeps alive;
// it is as thread-safe as `&[T]` is, which needs `T: Sync` for both.
unsafe impl<T: Sync> Send for Huge<T> {}
// SAFETY: as above.
unsafe impl<T: Sync> Sync for Huge<T> {}

impl<T> Clone for Huge<T> {
    fn clone(&self) -> Self {
        Self {
            ptr: self.ptr,
            len: self.len,
            region: Arc::clone(&self.region),
            _t: PhantomData,
        }
    }
}

impl<T> std::ops::Deref for Huge<T> {
    type Target = [T];
    #[inline(always)]
    fn deref(&self) -> &[T] {
        // SAFETY: `ptr` is aligned for `T` and points to `len` values of
        // `T` written by `pack` (or is dangling with `len == 0`), inside a
        // region that `self.region` keeps alive and nobody writes again.
        unsafe { std::slice::from_raw_parts(self.ptr.as_ptr(), self.len) }
    }
}

impl<T: std::fmt::Debug> std::fmt::Debug for Huge<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

impl<T> Huge<T> {
    /// True when the region is a huge-page advised mapping rather than a
    /// heap allocation (whether the kernel did back it with huge pages is
    /// its own choice: see `AnonHugePages` in `/proc/self/smaps`).
    pub fn is_mapped(&self) -> bool {
        #[cfg(target_os = "linux")]
        if matches!(self.region.backing, Backing::Mapped(_)) {
            return true;
        }
        false
    }

    /// The region's first byte, for tests of its alignment.
    #[cfg(test)]
    fn region_base(&self) -> usize {
        self.region.base.as_ptr() as usize
    }
}

/// Where each part of a packing starts, and the region's size.
fn layout(parts: &[(usize, usize)]) -> (Vec<usize>, usize) {
    let mut offsets = Vec::with_capacity(parts.len());
    let mut end = 0usize;
    for &(bytes, align) in parts {
        assert!(align <= PART_ALIGN, "a part aligned beyond a cache line");
        let start = end.next_multiple_of(PART_ALIGN);
        offsets.push(start);
        end = start.checked_add(bytes).expect("region size overflows");
    }
    (offsets, end)
}

/// Copies `src` into the region at `offset` and hands out the array.
///
/// # Safety
/// `region` must be freshly allocated, not yet shared, with
/// `offset + size_of_val(src)` within it and `offset` a multiple of
/// `align_of::<T>()` (as [`layout`] gives).
unsafe fn put<T: Copy>(region: &Arc<Region>, offset: usize, src: &[T]) -> Huge<T> {
    let ptr = if src.is_empty() {
        NonNull::dangling()
    } else {
        // SAFETY: in bounds and aligned by the caller's contract.
        let dst = unsafe { region.base.as_ptr().add(offset).cast::<T>() };
        // SAFETY: `dst` is valid for `src.len()` writes (above), the region
        // is fresh so it cannot overlap `src`, and nothing reads it yet.
        unsafe { std::ptr::copy_nonoverlapping(src.as_ptr(), dst, src.len()) };
        NonNull::new(dst).expect("a region's base is not null")
    };
    Huge {
        ptr,
        len: src.len(),
        region: Arc::clone(region),
        _t: PhantomData,
    }
}

/// A fresh, unwritten region of `bytes` (nothing allocated for 0).
fn fresh_region(bytes: usize) -> Arc<Region> {
    Arc::new(if bytes == 0 {
        Region {
            base: NonNull::dangling(),
            backing: Backing::None,
        }
    } else {
        Region::new(bytes)
    })
}

/// Packs four arrays into one region (one run of memory, each part on a
/// cache line boundary), huge-page backed where possible.
pub fn pack4<A: Copy, B: Copy, C: Copy, D: Copy>(
    a: &[A],
    b: &[B],
    c: &[C],
    d: &[D],
) -> (Huge<A>, Huge<B>, Huge<C>, Huge<D>) {
    let (offsets, bytes) = layout(&[
        (size_of_val(a), align_of::<A>()),
        (size_of_val(b), align_of::<B>()),
        (size_of_val(c), align_of::<C>()),
        (size_of_val(d), align_of::<D>()),
    ]);
    let region = fresh_region(bytes);
    // SAFETY: `region` is fresh and not shared yet (each `put` clones the
    // `Arc` but nothing reads through those until all four are written);
    // `layout` put each part in bounds on a multiple of its alignment (a
    // part of zero bytes is never written).
    unsafe {
        (
            put(&region, offsets[0], a),
            put(&region, offsets[1], b),
            put(&region, offsets[2], c),
            put(&region, offsets[3], d),
        )
    }
}

/// [`pack4`] with its first part gathered from `values` instead of copied
/// from a slice: the rows `order` of the row-major `values` (`n_cols` each,
/// `n_cols >= 1`), in that order, followed by `order` itself. The index's
/// points in leaf order are so written once, straight into the region:
/// gathering them into a matrix first and copying that in made a small
/// index's build touch twice the fresh memory.
///
/// A region too small for huge pages ([`MIN_HUGE_BYTES`], or any size off
/// Linux) is not packed: each array keeps the vector it was built in
/// ([`owned`]) and the gathered rows get one of their own, so a small
/// index's build allocates and touches what it did before the packing.
pub fn pack4_gathered<C, D>(
    values: &[f64],
    n_cols: usize,
    order: Vec<u32>,
    c: Vec<C>,
    d: Vec<D>,
) -> (Huge<f64>, Huge<u32>, Huge<C>, Huge<D>)
where
    C: Copy + std::fmt::Debug + Send + Sync + 'static,
    D: Copy + std::fmt::Debug + Send + Sync + 'static,
{
    assert!(n_cols >= 1, "rows of no values");
    let n_values = order
        .len()
        .checked_mul(n_cols)
        .expect("region size overflows");
    let (offsets, bytes) = layout(&[
        (n_values * size_of::<f64>(), align_of::<f64>()),
        (size_of_val(&order[..]), align_of::<u32>()),
        (size_of_val(&c[..]), align_of::<C>()),
        (size_of_val(&d[..]), align_of::<D>()),
    ]);
    if !(cfg!(target_os = "linux") && bytes >= MIN_HUGE_BYTES) {
        let mut points = Vec::with_capacity(n_values);
        for &r in &order {
            points.extend_from_slice(&values[r as usize * n_cols..(r as usize + 1) * n_cols]);
        }
        return (owned(points), owned(order), owned(c), owned(d));
    }
    let (order, c, d) = (&order[..], &c[..], &d[..]);
    let region = fresh_region(bytes);
    let points = if n_values == 0 {
        Huge {
            ptr: NonNull::dangling(),
            len: 0,
            region: Arc::clone(&region),
            _t: PhantomData,
        }
    } else {
        // SAFETY: `layout` put the first part at offset 0 of the fresh
        // region, `n_values` f64 long and aligned for f64 (the region is
        // aligned to a cache line at least).
        let dst = unsafe { region.base.as_ptr().add(offsets[0]).cast::<f64>() };
        for (i, &r) in order.iter().enumerate() {
            // Indexing checks the row is in `values`.
            let row = &values[r as usize * n_cols..(r as usize + 1) * n_cols];
            // SAFETY: row `i` of the part is in bounds (`i < order.len()`),
            // the region is fresh so it cannot overlap `values`, and
            // nothing reads it yet.
            unsafe { std::ptr::copy_nonoverlapping(row.as_ptr(), dst.add(i * n_cols), n_cols) };
        }
        Huge {
            ptr: NonNull::new(dst).expect("a region's base is not null"),
            len: n_values,
            region: Arc::clone(&region),
            _t: PhantomData,
        }
    };
    // SAFETY: as in `pack4`: the region is fresh and not read yet, and
    // `layout` put each part in bounds on a multiple of its alignment.
    let (rows, c, d) = unsafe {
        (
            put(&region, offsets[1], order),
            put(&region, offsets[2], c),
            put(&region, offsets[3], d),
        )
    };
    (points, rows, c, d)
}

/// One array in the vector it was built in, shared by reference count
/// like a packed one; no copy, no new memory.
pub fn owned<T: std::fmt::Debug + Send + Sync + 'static>(v: Vec<T>) -> Huge<T> {
    let len = v.len();
    // A vector's pointer is never null (dangling when it holds nothing).
    let ptr = NonNull::new(v.as_ptr().cast_mut()).expect("a vector's pointer is not null");
    // Moving the vector into the box moves its header, not its buffer, so
    // `ptr` stays valid for as long as the region holds the box; nothing
    // reaches the vector mutably again.
    let region = Arc::new(Region {
        base: NonNull::dangling(),
        backing: Backing::Owned(Box::new(v)),
    });
    Huge {
        ptr,
        len,
        region,
        _t: PhantomData,
    }
}

/// Packs one array: [`pack4`] with three empty parts.
#[cfg(test)]
fn pack<T: Copy>(src: &[T]) -> Huge<T> {
    pack4::<T, u8, u8, u8>(src, &[], &[], &[]).0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq)]
    struct Pair {
        value: f64,
        dim: u32,
    }

    /// Small parts live on the heap, large ones in a mapping; both read
    /// back what was packed, each part aligned, in one run of memory.
    #[test]
    fn packed_parts_read_back_what_was_packed_small_and_large() {
        for n in [0usize, 1, 7, 100, 300_000] {
            let a: Vec<f64> = (0..n).map(|i| i as f64 * 0.5 - 3.0).collect();
            let b: Vec<u32> = (0..n as u32 / 2 + 1).rev().collect();
            let c: Vec<[[f64; 3]; 2]> = (0..n / 7)
                .map(|i| [[i as f64; 3], [-(i as f64); 3]])
                .collect();
            let d: Vec<Pair> = (0..n / 3)
                .map(|i| Pair {
                    value: i as f64,
                    dim: i as u32 % 5,
                })
                .collect();
            let (ha, hb, hc, hd) = pack4(&a, &b, &c, &d);
            assert_eq!(&*ha, &a[..]);
            assert_eq!(&*hb, &b[..]);
            assert_eq!(&*hc, &c[..]);
            assert_eq!(&*hd, &d[..]);
            for p in [
                ha.as_ptr() as usize,
                hb.as_ptr() as usize,
                hc.as_ptr() as usize,
                hd.as_ptr() as usize,
            ] {
                assert_eq!(p % align_of::<f64>(), 0);
            }
            let bytes = size_of_val(&a[..]) + size_of_val(&b[..]) + size_of_val(&c[..]);
            let large = bytes + size_of_val(&d[..]) >= MIN_HUGE_BYTES;
            if cfg!(target_os = "linux") && large {
                assert!(ha.is_mapped(), "{n} values");
                assert_eq!(ha.region_base() % HUGE_PAGE_BYTES, 0);
            } else if !large {
                assert!(!ha.is_mapped(), "{n} values");
            }
        }
    }

    /// The gathered first part holds the rows in the order given, the
    /// second that order, small and large alike.
    #[test]
    fn gathered_rows_follow_the_order_small_and_large() {
        for n in [0usize, 1, 5, 100_000] {
            let values: Vec<f64> = (0..3 * n).map(|i| i as f64 * 0.25).collect();
            let order: Vec<u32> = (0..n as u32).map(|i| (i * 7 + 3) % n as u32).collect();
            let boxes: Vec<[f64; 2]> = (0..n / 32).map(|i| [i as f64, -(i as f64)]).collect();
            let (p, r, c, d) =
                pack4_gathered::<u8, [f64; 2]>(&values, 3, order.clone(), vec![], boxes.clone());
            // Small: each array in its own vector; large: one mapping.
            let large = (3 * n * 8 + 4 * n + 16 * (n / 32)) >= MIN_HUGE_BYTES;
            assert_eq!(p.is_mapped(), large && cfg!(target_os = "linux"), "{n}");
            assert_eq!(&*r, &order[..]);
            assert!(c.is_empty());
            assert_eq!(&*d, &boxes[..]);
            assert_eq!(p.len(), 3 * n);
            for (i, &row) in order.iter().enumerate() {
                let row = row as usize;
                assert_eq!(&p[3 * i..3 * i + 3], &values[3 * row..3 * row + 3]);
            }
        }
    }

    /// A clone reads the same memory and outlives the original; dropping
    /// every holder frees the region (many large regions in a row would
    /// otherwise grow the resident memory by their size each).
    #[test]
    fn clones_share_the_region_and_the_last_one_frees_it() {
        let v: Vec<u64> = (0..400_000).collect();
        let h = pack(&v);
        let c = h.clone();
        assert_eq!(c.as_ptr(), h.as_ptr());
        drop(h);
        assert_eq!(&*c, &v[..]);
        let threads: Vec<_> = (0..2)
            .map(|_| {
                let c = c.clone();
                std::thread::spawn(move || c.iter().sum::<u64>())
            })
            .collect();
        for t in threads {
            assert_eq!(t.join().unwrap(), v.iter().sum::<u64>());
        }
        drop(c);
        #[cfg(target_os = "linux")]
        {
            let before = resident_kib();
            for i in 0..64u64 {
                let big: Vec<u64> = (0..(4 << 20) / 8).map(|j| j ^ i).collect();
                let h = pack(&big);
                assert_eq!(h[17], 17 ^ i);
            }
            // 64 regions of 4 MiB that were never freed would add 256 MiB.
            assert!(resident_kib() < before + 64 * 1024, "regions leak");
        }
    }

    #[cfg(target_os = "linux")]
    fn resident_kib() -> u64 {
        let s = std::fs::read_to_string("/proc/self/statm").unwrap();
        let pages: u64 = s.split_whitespace().nth(1).unwrap().parse().unwrap();
        pages * 4
    }

    /// Where the kernel offers transparent huge pages to advised memory,
    /// a large packed region is backed by them (`AnonHugePages` of its
    /// mapping in `/proc/self/smaps`).
    #[cfg(target_os = "linux")]
    #[test]
    fn a_large_region_gets_huge_pages_where_the_kernel_offers_them() {
        let mode = std::fs::read_to_string("/sys/kernel/mm/transparent_hugepage/enabled")
            .unwrap_or_default();
        if !(mode.contains("[madvise]") || mode.contains("[always]")) {
            return;
        }
        let v: Vec<f64> = (0..(4 << 20) / 8).map(|i| i as f64).collect();
        let h = pack(&v);
        assert!(h.is_mapped());
        let kib = anon_huge_kib(h.region_base());
        assert!(
            kib >= 2048,
            "AnonHugePages {kib} kB in the region's mapping"
        );
    }

    /// `AnonHugePages` of the mapping that starts at `base`.
    #[cfg(target_os = "linux")]
    fn anon_huge_kib(base: usize) -> u64 {
        let smaps = std::fs::read_to_string("/proc/self/smaps").unwrap();
        let mut inside = false;
        for line in smaps.lines() {
            if let Some((range, _)) = line.split_once(' ')
                && let Some((lo, hi)) = range.split_once('-')
                && let (Ok(lo), Ok(hi)) =
                    (usize::from_str_radix(lo, 16), usize::from_str_radix(hi, 16))
            {
                inside = (lo..hi).contains(&base);
            } else if inside && let Some(rest) = line.strip_prefix("AnonHugePages:") {
                return rest.trim().trim_end_matches("kB").trim().parse().unwrap();
            }
        }
        0
    }
}

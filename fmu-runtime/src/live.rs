//! The process-wide table of live instances. The `fmi2Component` an importer receives is the
//! address of a slot of this table, not the address of the instance: the guard checks that a
//! component lies on a slot (address arithmetic only) and reads the slot, which holds the
//! instance or null once it has been freed. A freed, foreign or random component is therefore
//! refused without reading any memory but this table's: a second fmi2FreeInstance, or any call
//! after it, touches no freed memory.
//!
//! The table is the only state the instances share. Lookups are one atomic load, so the calls of
//! different instances on different threads never wait for each other; fmi2Instantiate and
//! fmi2FreeInstance take a short lock. Slots are handed out round-robin, so a component that was
//! freed names no new instance until [`CAPACITY`] more have been created.

use std::ptr;
use std::sync::atomic::{AtomicPtr, AtomicUsize, Ordering};
use std::sync::Mutex;

use crate::instance::Instance;

/// The most instances that can be alive at once in one process.
pub const CAPACITY: usize = 4096;

static SLOTS: [AtomicPtr<Instance>; CAPACITY] =
    [const { AtomicPtr::new(ptr::null_mut()) }; CAPACITY];
/// Where the search for a free slot starts (the slot after the last one handed out).
static NEXT: AtomicUsize = AtomicUsize::new(0);
/// Serializes the writers (fmi2Instantiate, fmi2FreeInstance); readers never take it.
static WRITERS: Mutex<()> = Mutex::new(());

/// The slot index a component names, if it names one.
#[inline]
fn index_of(c: *const std::ffi::c_void) -> Option<usize> {
    let base = SLOTS.as_ptr() as usize;
    let offset = (c as usize).wrapping_sub(base);
    let size = std::mem::size_of::<AtomicPtr<Instance>>();
    (offset < CAPACITY * size && offset % size == 0).then_some(offset / size)
}

/// Stores `inst` in a free slot and returns the component that names it, or gives `inst` back
/// when every slot is taken.
pub fn insert(inst: Box<Instance>) -> Result<*mut std::ffi::c_void, Box<Instance>> {
    let _w = WRITERS.lock().unwrap_or_else(|e| e.into_inner());
    let start = NEXT.load(Ordering::Relaxed);
    for k in (0..CAPACITY).map(|i| (start + i) % CAPACITY) {
        if SLOTS[k].load(Ordering::Relaxed).is_null() {
            SLOTS[k].store(Box::into_raw(inst), Ordering::Release);
            NEXT.store((k + 1) % CAPACITY, Ordering::Relaxed);
            return Ok(&SLOTS[k] as *const AtomicPtr<Instance> as *mut std::ffi::c_void);
        }
    }
    Err(inst)
}

/// The live instance that `c` names, or None for null, freed, foreign and random components.
#[inline]
pub fn get(c: *const std::ffi::c_void) -> Option<*mut Instance> {
    let p = SLOTS[index_of(c)?].load(Ordering::Acquire);
    (!p.is_null()).then_some(p)
}

/// Takes the instance that `c` names out of the table; None if it names none (null, freed
/// already, foreign).
pub fn remove(c: *const std::ffi::c_void) -> Option<Box<Instance>> {
    let k = index_of(c)?;
    let _w = WRITERS.lock().unwrap_or_else(|e| e.into_inner());
    let p = SLOTS[k].swap(ptr::null_mut(), Ordering::AcqRel);
    // SAFETY: every non-null slot holds a pointer from Box::into_raw in `insert`, and the swap
    // makes this the only place that takes it back.
    (!p.is_null()).then(|| unsafe { Box::from_raw(p) })
}

#[cfg(test)]
mod tests {
    use super::index_of;

    #[test]
    fn only_slot_addresses_name_slots() {
        let base = super::SLOTS.as_ptr() as usize;
        let size = std::mem::size_of::<usize>();
        assert_eq!(index_of(base as *const _), Some(0));
        assert_eq!(index_of((base + 3 * size) as *const _), Some(3));
        assert_eq!(index_of((base + 1) as *const _), None);
        assert_eq!(index_of((base + super::CAPACITY * size) as *const _), None);
        assert_eq!(index_of(std::ptr::null()), None);
        assert_eq!(index_of((base.wrapping_sub(size)) as *const _), None);
        let on_heap = Box::new(0u64);
        assert_eq!(index_of(&*on_heap as *const u64 as *const _), None);
    }
}

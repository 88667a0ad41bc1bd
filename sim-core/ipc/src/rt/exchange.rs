//! A lock-free handover of boxed values between a real-time thread and a helper thread.
//!
//! The helper builds a new value (a `Model` + `Data`, allocated off the real-time thread)
//! and [`offer`](Exchange::offer)s it. The real-time thread, once per tick,
//! [`swap_in`](Exchange::swap_in)s it in place of its current value and leaves the old one in
//! the return slot; the helper [`collect`](Exchange::collect)s and drops it. The real-time
//! side does two loads, one swap and one store: no allocation, no free, no lock, no syscall
//! (a `Box` moves through the slots as a raw pointer).
//!
//! One value travels at a time: `offer` refuses while a value is pending or the previous
//! old one has not been collected, and `swap_in` waits (does nothing) while the return slot
//! is full. So the helper's protocol is: offer, then collect until the old value comes back
//! (or withdraw), and only then offer again.

use std::ptr;
use std::sync::atomic::{AtomicPtr, Ordering};

/// Two single-value slots: new values in, old values out.
#[derive(Debug)]
pub struct Exchange<T> {
    incoming: AtomicPtr<T>,
    outgoing: AtomicPtr<T>,
}

impl<T> Default for Exchange<T> {
    fn default() -> Self {
        Self::new()
    }
}

// SAFETY: values move between threads whole, through the atomics; `T: Send` is required.
unsafe impl<T: Send> Sync for Exchange<T> {}
unsafe impl<T: Send> Send for Exchange<T> {}

impl<T> Exchange<T> {
    /// Both slots empty.
    pub const fn new() -> Exchange<T> {
        Exchange {
            incoming: AtomicPtr::new(ptr::null_mut()),
            outgoing: AtomicPtr::new(ptr::null_mut()),
        }
    }

    /// Helper side: puts `value` up for the real-time thread. Gives it back when a value is
    /// still pending or an old one waits to be collected.
    pub fn offer(&self, value: Box<T>) -> Result<(), Box<T>> {
        if !self.outgoing.load(Ordering::Acquire).is_null() {
            return Err(value);
        }
        let p = Box::into_raw(value);
        match self.incoming.compare_exchange(
            ptr::null_mut(),
            p,
            Ordering::AcqRel,
            Ordering::Acquire,
        ) {
            Ok(_) => Ok(()),
            // SAFETY: `p` came from `Box::into_raw` above and was not published.
            Err(_) => Err(unsafe { Box::from_raw(p) }),
        }
    }

    /// Helper side: takes back the offered value if the real-time thread has not taken it.
    pub fn withdraw(&self) -> Option<Box<T>> {
        let p = self.incoming.swap(ptr::null_mut(), Ordering::AcqRel);
        // SAFETY: a non-null incoming pointer is an offered `Box` nobody else owns now.
        (!p.is_null()).then(|| unsafe { Box::from_raw(p) })
    }

    /// Helper side: the old value the real-time thread gave back, if any.
    pub fn collect(&self) -> Option<Box<T>> {
        let p = self.outgoing.swap(ptr::null_mut(), Ordering::AcqRel);
        // SAFETY: a non-null outgoing pointer is a `Box` the real-time thread gave up.
        (!p.is_null()).then(|| unsafe { Box::from_raw(p) })
    }

    /// A value is offered and not yet taken.
    pub fn pending(&self) -> bool {
        !self.incoming.load(Ordering::Acquire).is_null()
    }

    /// Real-time side: replaces `current` by the offered value, if there is one and the
    /// return slot is free, and puts the old value in the return slot. Returns whether it
    /// swapped. Never allocates or frees.
    pub fn swap_in(&self, current: &mut Box<T>) -> bool {
        if self.incoming.load(Ordering::Acquire).is_null()
            || !self.outgoing.load(Ordering::Acquire).is_null()
        {
            return false;
        }
        let p = self.incoming.swap(ptr::null_mut(), Ordering::AcqRel);
        if p.is_null() {
            return false; // withdrawn meanwhile
        }
        // SAFETY: `p` is an offered `Box`, now owned by this thread alone.
        let new = unsafe { Box::from_raw(p) };
        let old = std::mem::replace(current, new);
        self.outgoing.store(Box::into_raw(old), Ordering::Release);
        true
    }
}

impl<T> Drop for Exchange<T> {
    fn drop(&mut self) {
        drop(self.withdraw());
        drop(self.collect());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn one_value_at_a_time_round_trips() {
        let x = Exchange::new();
        let mut cur = Box::new(1);
        assert!(!x.swap_in(&mut cur));
        x.offer(Box::new(2)).unwrap();
        assert_eq!(
            *x.offer(Box::new(3)).unwrap_err(),
            3,
            "one pending at a time"
        );
        assert!(x.swap_in(&mut cur));
        assert_eq!(*cur, 2);
        assert_eq!(
            *x.offer(Box::new(4)).unwrap_err(),
            4,
            "old value not collected"
        );
        assert_eq!(x.collect().map(|b| *b), Some(1));
        x.offer(Box::new(5)).unwrap();
        assert_eq!(x.withdraw().map(|b| *b), Some(5));
        assert!(!x.swap_in(&mut cur));
        x.offer(Box::new(6)).unwrap(); // dropped with the exchange
    }

    #[test]
    fn values_cross_threads_without_loss() {
        let x = Arc::new(Exchange::<u64>::new());
        let rt = {
            let x = Arc::clone(&x);
            std::thread::spawn(move || {
                let mut cur = Box::new(0u64);
                let mut seen = 0;
                while *cur != 1000 {
                    if x.swap_in(&mut cur) {
                        assert!(*cur > seen);
                        seen = *cur;
                    }
                    std::hint::spin_loop();
                }
            })
        };
        // The helper's protocol: offer, then collect the old value before the next offer.
        for next in 1..=1000u64 {
            assert!(x.offer(Box::new(next)).is_ok());
            loop {
                if let Some(old) = x.collect() {
                    assert_eq!(*old, next - 1);
                    break;
                }
                std::hint::spin_loop();
            }
        }
        rt.join().unwrap();
    }
}

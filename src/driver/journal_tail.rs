//! What a journal's damaged tail held: the message [`crate::driver::journal::read`] gives
//! when it stops at a torn or corrupt frame (`Loaded::dropped`), with the records it drops
//! counted where the frames' lengths can be trusted.

use super::journal::{next_frame, FRAME_HEAD};

/// What was dropped from offset `at` on, where the first frame is bad for reason `why`: the
/// records dropped, counted by walking the frames' lengths from `at` when every frame after
/// the bad one passes its check (a torn last frame aside); otherwise the bytes alone.
/// `largest`: the longest valid record frame before `at` (bytes), to judge whether a tail
/// whose first frame runs past the end is one torn record or a damaged length.
pub(super) fn describe_tail(bytes: &[u8], at: usize, why: &str, largest: usize) -> String {
    let tail = bytes.len() - at;
    let redone = |n: usize| match n {
        1 => format!("{why}; that last record ({tail} bytes) was dropped and is redone"),
        n => format!(
            "{why}; {n} records from offset {at} to the end ({tail} bytes) were dropped and are \
             redone"
        ),
    };
    let uncounted = || {
        format!(
            "{why}; the {tail} bytes from offset {at} to the end were dropped and are redone \
             (the records among them cannot be counted)"
        )
    };
    // The bad frame's own extent, when its length fits in the file.
    let head = |p: usize| -> Option<usize> {
        let rest = bytes.get(p..)?;
        let len = u32::from_le_bytes(rest.get(0..4)?.try_into().ok()?) as usize;
        (rest.len() >= FRAME_HEAD && len <= rest.len() - FRAME_HEAD).then_some(FRAME_HEAD + len)
    };
    let Some(first) = head(at) else {
        // Torn: its length runs past the end (or its head is cut). One record unless the tail is
        // longer than a record can be, when the length itself is damaged.
        return if largest == 0 || tail <= 2 * largest {
            redone(1)
        } else {
            uncounted().replacen("(torn)", "(torn, or its length is damaged)", 1)
        };
    };
    let mut n = 1;
    let mut p = at + first;
    while p < bytes.len() {
        match next_frame(bytes, p) {
            Ok(Some((_, next))) => {
                n += 1;
                p = next;
            }
            // A torn last frame counts as one more record once a checked frame has shown that
            // the walk is in step (else the bad frame's own length may be what is damaged).
            Err(w) if n > 1 && w.ends_with("(torn)") && head(p).is_none() => {
                n += 1;
                break;
            }
            _ => return uncounted(),
        }
    }
    redone(n)
}

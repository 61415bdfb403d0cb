//! How far the screen lags the input, counted in frames, and how many frames wait behind the
//! GPU: measured from outside the renderer, by wgpu's own word that a frame's work (its
//! scene, its present) is done (`Queue::on_submitted_work_done`), so that a renderer that let
//! frames pile up would be caught here rather than trusted.
//!
//! A frame's number is the script's (drawn and skipped frames both count). An input applied
//! in frame F is on screen once the work of frame F is done; it is seen done when a later
//! frame G starts its render (the renderer polls the device there, which runs the callbacks):
//! its latency is G − F frames. With one frame left in flight ([`engine::render::FRAMES_IN_FLIGHT`])
//! a GPU that is the bottleneck gives 2: frame F+1 is recorded while the GPU draws F, and
//! F+2 waits for F before it submits. Rejected: reading the window back (`xwd`) to see when
//! a change shows, which takes longer than a frame and cannot name the frame it saw.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// The inputs waiting to show, the frames done, and what was seen.
#[derive(Default)]
pub struct Latency {
    /// One past the last frame whose work is done (0: none yet); set by wgpu's callbacks.
    done: Arc<AtomicU64>,
    /// One past the last frame submitted.
    submitted: u64,
    /// Frames whose inputs have not shown yet.
    waiting: Vec<u64>,
    /// Frames started while the frame before them was still on the GPU.
    pub frames_behind: u64,
    /// The most frames found submitted and unfinished when a frame was submitted.
    pub max_behind: u64,
    /// Frames whose submission was measured.
    pub frames: u64,
    /// Each input shown: its frame and its latency in frames.
    pub shown: Vec<(u64, u64)>,
    /// Those not yet taken for the event record ([`Latency::take_fresh`]).
    fresh: Vec<(u64, u64)>,
}

impl Latency {
    /// An input (a key going down) applied in frame `frame`.
    pub fn input(&mut self, frame: u64) {
        if self.waiting.last() != Some(&frame) {
            self.waiting.push(frame);
        }
    }

    /// Frame `frame`'s scene was just handed to the renderer, which polled the device first:
    /// counts the frames still unfinished before it, and the inputs now on screen (returned,
    /// with their latency; also kept for [`Latency::take_fresh`]).
    pub fn rendering(&mut self, frame: u64) -> Vec<(u64, u64)> {
        let done = self.done.load(Ordering::Acquire);
        let behind = self.submitted.saturating_sub(done);
        self.frames += 1;
        self.max_behind = self.max_behind.max(behind);
        if behind > 0 {
            self.frames_behind += 1;
        }
        let (shown, waiting): (Vec<u64>, Vec<u64>) =
            self.waiting.iter().partition(|&&input| input < done);
        self.waiting = waiting;
        let shown: Vec<(u64, u64)> = shown.into_iter().map(|f| (f, frame - f)).collect();
        self.shown.extend(&shown);
        self.fresh.extend(&shown);
        shown
    }

    /// The inputs shown since the last call, with their latency in frames.
    pub fn take_fresh(&mut self) -> Vec<(u64, u64)> {
        std::mem::take(&mut self.fresh)
    }

    /// Frame `frame`'s last work (the present's) was just submitted on `queue`.
    pub fn submitted(&mut self, queue: &wgpu::Queue, frame: u64) {
        self.submitted = frame + 1;
        let done = Arc::clone(&self.done);
        queue.on_submitted_work_done(move || {
            done.fetch_max(frame + 1, Ordering::AcqRel);
        });
    }

    /// The device was lost: the frames submitted to it will never be done, so they count as
    /// done (their inputs as shown when the next frame renders).
    pub fn restart(&mut self) {
        self.done.fetch_max(self.submitted, Ordering::AcqRel);
    }

    /// The largest latency seen, in frames (None: no input shown).
    pub fn max_latency(&self) -> Option<u64> {
        self.shown.iter().map(|&(_, l)| l).max()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_input_shows_when_its_frame_is_done_and_frames_behind_are_counted() {
        let mut latency = Latency::default();
        latency.input(3);
        // Frame 3 renders; frames 1 and 2 were submitted, only 1 done.
        latency.submitted = 3;
        latency.done.store(2, Ordering::Release);
        assert!(latency.rendering(3).is_empty());
        assert_eq!((latency.max_behind, latency.frames_behind), (1, 1));
        latency.submitted = 4;
        latency.done.store(3, Ordering::Release);
        assert!(latency.rendering(4).is_empty(), "frame 3 is not done yet");
        latency.submitted = 5;
        latency.done.store(4, Ordering::Release);
        assert_eq!(latency.rendering(5), [(3, 2)]);
        assert_eq!(latency.max_latency(), Some(2));
        latency.done.store(5, Ordering::Release);
        latency.rendering(6);
        assert_eq!(latency.frames_behind, 3, "frame 6 found nothing behind");
    }
}

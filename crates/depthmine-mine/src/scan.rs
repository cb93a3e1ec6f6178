//! The decoding side of a video's pass: the source, the shot detector and the pair plan,
//! giving one [`Scanned`] step per frame. [`scan_video`] runs it in line with the pass, or on
//! a thread of its own up to `ahead` frames in front, so that decoding the next segment
//! overlaps the reconstruction of the last one (the pass sees the same steps in the same
//! order either way, so the output is the same).

use std::sync::mpsc::{sync_channel, Receiver};
use std::time::Instant;

use depthmine_video::{FrameSize, FrameSource, Shot, ShotDetector, VideoError};

use crate::frame_window::HeldFrame;
use crate::plan::{FramePair, LaterUse, PairPlanner};
use crate::video_job::{ms, OpenSource};

/// One step of decoding.
pub(crate) enum Scanned {
    /// The source opened; its frames have this working size.
    Opened(FrameSize),
    /// The source could not be opened.
    OpenFailed(VideoError),
    /// A frame: held when it lies on the pair grid (with its preview when the pre-screen
    /// needs it), and the pairs of the segment it closed.
    Frame {
        held: Option<HeldFrame>,
        closed: Vec<FramePair>,
        /// The plan after this frame: which held frames later pairs may use.
        later: LaterUse,
        /// Decoding and colour conversion, ms.
        decode_ms: f64,
        /// Shot detection and planning, ms.
        shots_ms: f64,
    },
    /// The end, or decoding broke off (`error`): the pairs the plan still had.
    End {
        closed: Vec<FramePair>,
        error: Option<VideoError>,
    },
}

/// The shot detector and the pair plan, fed every frame of the source.
pub(crate) struct Scanner {
    pub(crate) detector: ShotDetector,
    pub(crate) planner: PairPlanner,
    /// Whether grid frames keep their previews (for the pre-screen).
    pub(crate) keep_previews: bool,
}

impl Scanner {
    /// The next step from `source` (after [`Scanned::End`] the caller stops).
    fn step(&mut self, source: &mut dyn FrameSource) -> Scanned {
        let t = Instant::now();
        let mut shots_ms = 0.0;
        let mut closed: Vec<FramePair> = Vec::new();
        let (detector, planner) = (&mut self.detector, &mut self.planner);
        // Every frame feeds the shot detector (on its preview); only frames on the pair grid
        // are converted at full size and held.
        let next = source.next_scanned(&mut |preview| {
            let t = Instant::now();
            let new_shot = detector.push(preview);
            let frame = planner.push(new_shot);
            closed = frame.pairs;
            shots_ms += ms(t);
            frame.on_grid
        });
        match next {
            Ok(Some(scanned)) => Scanned::Frame {
                held: scanned.full.map(|frame| match self.keep_previews {
                    true => HeldFrame::with_preview(frame, scanned.preview),
                    false => HeldFrame::new(frame),
                }),
                closed,
                later: self.planner.later_use(),
                decode_ms: ms(t) - shots_ms,
                shots_ms,
            },
            Ok(None) => {
                closed.extend(self.planner.finish());
                Scanned::End { closed, error: None }
            }
            Err(e) => {
                closed.extend(self.planner.finish());
                Scanned::End { closed, error: Some(e) }
            }
        }
    }

    /// Opens the source with `open`, then steps through it, handing each step to `send`
    /// until the end or until `send` says stop.
    fn run(&mut self, open: OpenSource, send: &mut dyn FnMut(Scanned) -> bool) {
        let mut source = match open() {
            Ok(source) => source,
            Err(e) => {
                send(Scanned::OpenFailed(e));
                return;
            }
        };
        if !send(Scanned::Opened(source.size())) {
            return;
        }
        loop {
            let step = self.step(source.as_mut());
            let end = matches!(step, Scanned::End { .. });
            if !send(step) || end {
                return;
            }
        }
    }

    /// The shots found.
    pub(crate) fn into_shots(self) -> Vec<Shot> {
        self.detector.finish()
    }
}

/// Runs `scanner` over the source from `open` and gives every step to `consume` in order;
/// `consume` returns `Some(result)` to stop (it must by [`Scanned::End`] or a failed open).
/// With `ahead > 0` decoding runs on a thread of its own, at most `ahead` steps in front
/// (the memory of that many frames, a quarter of them at full size), else in line. Returns
/// the scanner (for its shots) and `consume`'s result.
pub(crate) fn scan_video<R>(
    mut scanner: Scanner,
    open: OpenSource,
    ahead: usize,
    consume: &mut dyn FnMut(Scanned) -> Option<R>,
) -> (Scanner, Option<R>) {
    if ahead == 0 {
        let mut result = None;
        scanner.run(open, &mut |step| {
            result = consume(step);
            result.is_none()
        });
        return (scanner, result);
    }
    std::thread::scope(|scope| {
        let (tx, rx) = sync_channel(ahead);
        let decoder = scope.spawn(move || {
            // A failed send: the pass stopped (an output error), so decoding stops too.
            scanner.run(open, &mut |step| tx.send(step).is_ok());
            scanner
        });
        let result = drain(&rx, consume);
        // Unblocks a decoder still waiting to send, so it sees the pass has stopped.
        drop(rx);
        match decoder.join() {
            Ok(scanner) => (scanner, result),
            Err(panic) => std::panic::resume_unwind(panic),
        }
    })
}

/// Steps from `rx` to `consume` until it returns a result or the decoder stops sending.
fn drain<R>(rx: &Receiver<Scanned>, consume: &mut dyn FnMut(Scanned) -> Option<R>) -> Option<R> {
    while let Ok(step) = rx.recv() {
        if let Some(result) = consume(step) {
            return Some(result);
        }
    }
    None
}

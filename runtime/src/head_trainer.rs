//! The visual head's trainer on its own lower-priority thread (paper, "Continual Terrain
//! Learning"; DESIGN "The realtime shape": learning off the realtime cycle), the head's
//! counterpart of [`crate::trainer`] with the same hand-over rules.
//!
//! The vision group sends [`HeadJob`]s (a box of finished, labelled keyframes) over a
//! bounded channel; the thread runs them through its [`HeadLearner`] (`vision.head_epochs`
//! passes, each frame once per pass, in order) and copies the result (head weights, batch-norm statistics, `F_A`) into the
//! job's recycled [`HeadPredictor`] box. Both boxes come back in the [`HeadResult`], so after
//! warm-up no side allocates for a hand-over. The vision group keeps at most one job in
//! flight and adopts it at its due cycle (deterministic mode, waiting if late) or when it
//! arrives (live mode): [`crate::executive`].
//!
//! For checkpoints the thread hands out a copy of its learner and takes a restored one
//! (commands on the same channel, so they run between jobs, in order).
//!
//! A frame whose step fails on its data (a non-finite loss) is skipped and counted in the
//! result; a learner fault (shapes) ends the thread and the next wait reports it.

use std::thread::JoinHandle;

use crossbeam_channel::{bounded, Receiver, Sender};

use cotrate_core::vision::{HeadLearner, HeadPredictor, LabelledFrame};
use cotrate_core::CoreError;

use crate::trainer::{lower_priority, TrainerOptions};
use crate::RuntimeError;

/// Finished keyframes of one job, preallocated (`capacity` frames).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct FrameBatch {
    frames: Vec<LabelledFrame>,
    reference: Vec<bool>,
    len: usize,
}

impl FrameBatch {
    pub fn new(capacity: usize, patches: usize, dim: usize) -> FrameBatch {
        FrameBatch {
            frames: (0..capacity)
                .map(|_| LabelledFrame::new(patches, dim))
                .collect(),
            reference: vec![false; capacity],
            len: 0,
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn is_full(&self) -> bool {
        self.len == self.frames.len()
    }

    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// The next free slot, to be filled and then kept with [`FrameBatch::commit`].
    pub fn slot(&mut self) -> Option<&mut LabelledFrame> {
        self.frames.get_mut(self.len)
    }

    /// Keeps the slot filled last, flagged as a reference frame or not.
    pub fn commit(&mut self, reference: bool) {
        if self.len < self.frames.len() {
            self.reference[self.len] = reference;
            self.len += 1;
        }
    }

    /// `(frame, reference)` in order.
    pub fn iter(&self) -> impl Iterator<Item = (&LabelledFrame, bool)> {
        self.frames[..self.len]
            .iter()
            .zip(self.reference.iter().copied())
    }
}

/// One training job of the head.
pub struct HeadJob {
    pub id: u64,
    pub frames: Box<FrameBatch>,
    /// The back buffer for the trained head.
    pub out: Box<HeadPredictor>,
}

/// A finished job: the trained head in `out`, and the boxes to recycle.
pub struct HeadResult {
    pub id: u64,
    pub frames: Box<FrameBatch>,
    pub out: Box<HeadPredictor>,
    pub steps: u64,
    /// Frames whose step failed on their data (skipped).
    pub failed_frames: u64,
}

enum Command {
    Train(HeadJob),
    Snapshot,
    Restore(Box<HeadLearner>),
}

enum Reply {
    Trained(HeadResult),
    Snapshot(Box<HeadLearner>),
    Fatal(CoreError),
}

/// Handle to the head's trainer thread.
pub struct HeadTrainerThread {
    tx: Sender<Command>,
    rx: Receiver<Reply>,
    handle: Option<JoinHandle<()>>,
    /// Nanoseconds blocked in [`HeadTrainerThread::wait_result`] since the last
    /// [`HeadTrainerThread::take_waited_ns`].
    waited_ns: std::cell::Cell<u64>,
}

impl HeadTrainerThread {
    pub fn spawn(mut learner: HeadLearner, opts: TrainerOptions) -> Result<Self, RuntimeError> {
        let (tx, crx) = bounded::<Command>(2);
        let (ctx, rx) = bounded::<Reply>(2);
        let handle = std::thread::Builder::new()
            .name("cotrate-head-trainer".into())
            .spawn(move || {
                lower_priority(&opts.policy);
                while let Ok(cmd) = crx.recv() {
                    let reply = match cmd {
                        Command::Train(job) => match train(&mut learner, job, opts.idle_after_base)
                        {
                            Ok(r) => {
                                if !opts.artificial_delay.is_zero() {
                                    std::thread::sleep(opts.artificial_delay);
                                }
                                Reply::Trained(r)
                            }
                            Err(e) => Reply::Fatal(e),
                        },
                        Command::Snapshot => Reply::Snapshot(Box::new(learner.clone())),
                        Command::Restore(state) => {
                            learner = *state;
                            continue;
                        }
                    };
                    let fatal = matches!(reply, Reply::Fatal(_));
                    if ctx.send(reply).is_err() || fatal {
                        return;
                    }
                }
            })
            .map_err(|e| RuntimeError::Io {
                path: "<thread>".into(),
                source: e,
            })?;
        Ok(HeadTrainerThread {
            tx,
            rx,
            handle: Some(handle),
            waited_ns: std::cell::Cell::new(0),
        })
    }

    pub fn submit(&self, job: HeadJob) -> Result<(), RuntimeError> {
        self.tx
            .send(Command::Train(job))
            .map_err(|_| RuntimeError::TrainerGone {
                what: "head submit",
            })
    }

    /// The learner's full state (checkpoint). Call with no job in flight: the vision group
    /// collects its result first ([`crate::vision_group::VisionGroup::snapshot`]).
    pub fn snapshot(&self) -> Result<Box<HeadLearner>, RuntimeError> {
        let gone = || RuntimeError::TrainerGone {
            what: "head snapshot",
        };
        self.tx.send(Command::Snapshot).map_err(|_| gone())?;
        match self.rx.recv() {
            Ok(Reply::Snapshot(s)) => Ok(s),
            Ok(Reply::Fatal(cause)) => Err(RuntimeError::TrainerFailed { cause }),
            Ok(Reply::Trained(_)) | Err(_) => Err(gone()),
        }
    }

    /// Replace the learner's state (checkpoint resume); taken before the next job.
    pub fn restore(&self, state: Box<HeadLearner>) -> Result<(), RuntimeError> {
        self.tx
            .send(Command::Restore(state))
            .map_err(|_| RuntimeError::TrainerGone {
                what: "head restore",
            })
    }

    fn reply(r: Result<Reply, ()>) -> Result<HeadResult, RuntimeError> {
        match r {
            Ok(Reply::Trained(r)) => Ok(r),
            Ok(Reply::Fatal(cause)) => Err(RuntimeError::TrainerFailed { cause }),
            Ok(Reply::Snapshot(_)) | Err(()) => Err(RuntimeError::TrainerGone {
                what: "head result",
            }),
        }
    }

    /// Block for the (single) job in flight.
    pub fn wait_result(&self) -> Result<HeadResult, RuntimeError> {
        let start = std::time::Instant::now();
        let r = self.rx.recv();
        let ns = u64::try_from(start.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.waited_ns.set(self.waited_ns.get() + ns);
        Self::reply(r.map_err(|_| ()))
    }

    /// Time blocked waiting for results since the last call (ns), then reset.
    pub fn take_waited_ns(&self) -> u64 {
        self.waited_ns.replace(0)
    }

    /// The result if it is there (live mode: never blocks).
    pub fn try_result(&self) -> Result<Option<HeadResult>, RuntimeError> {
        match self.rx.try_recv() {
            Ok(r) => Self::reply(Ok(r)).map(Some),
            Err(crossbeam_channel::TryRecvError::Empty) => Ok(None),
            Err(_) => Self::reply(Err(())).map(Some),
        }
    }
}

impl Drop for HeadTrainerThread {
    fn drop(&mut self) {
        let (dead, _) = bounded(0);
        self.tx = dead;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// Train on every frame of the job (none with `idle`: `bench cycle`'s idle trainer).
fn train(learner: &mut HeadLearner, mut job: HeadJob, idle: bool) -> Result<HeadResult, CoreError> {
    let before = learner.steps();
    let mut failed_frames = 0;
    for _ in 0..learner.epochs() {
        for (frame, reference) in job.frames.iter().filter(|_| !idle) {
            match learner.learn(frame, reference) {
                Ok(_) => {}
                Err(CoreError::NonFinite { .. } | CoreError::NotEnoughData { .. }) => {
                    failed_frames += 1
                }
                Err(e) => return Err(e),
            }
        }
    }
    job.out.copy_from(&learner.predictor);
    Ok(HeadResult {
        id: job.id,
        frames: job.frames,
        out: job.out,
        steps: learner.steps() - before,
        failed_frames,
    })
}

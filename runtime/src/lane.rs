//! Rate-monotonic lanes (DESIGN "The realtime shape"): the rate groups that are slower than
//! the proprioceptive base rate run on lanes of their own, each a cyclic executive on its own
//! thread with its own priority and optional CPU (`[timing]`), fed through one bounded
//! command queue and stepped by ticks the executive issues at the lane's due cycles.
//!
//! Determinism: a lane applies its commands (inputs, windows, poses, ticks) in the order the
//! executive issued them, whatever thread runs it and whenever, so a lane's state after tick
//! `c` depends only on what was issued before it. A consumer that needs a lane's result of
//! cycle `c` waits, in deterministic mode, until the lane has applied everything issued up to
//! that tick ([`LaneShared::wait_done`]); live mode never waits: a full queue drops the
//! command (counted) and a lane that is behind skips ticks (counted). [`LaneMode::Single`]
//! applies every command at once on the caller's thread: the same order, the same result.
//!
//! The proprioceptive lane is the thread that calls [`crate::executive::Executive::cycle`];
//! it never waits for another lane except on a full queue in deterministic mode (replay
//! backpressure, so that memory stays bounded).

use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;

use crossbeam_channel::{bounded, Receiver, Sender, TrySendError};
use parking_lot::{Condvar, MappedMutexGuard, Mutex, MutexGuard};
use serde::{Deserialize, Serialize};

use crate::rate_group::Mode;
use crate::timing::Timing;
use crate::RuntimeError;

/// How the lanes are scheduled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LaneMode {
    /// Every lane on its own thread (the default).
    #[default]
    Threads,
    /// Every lane stepped in turn on the caller's thread (hosts without threads).
    Single,
    /// Commands are queued; the host's own tasks apply them ([`LaneStepper::step`]).
    External,
}

impl std::str::FromStr for LaneMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "threads" => Ok(LaneMode::Threads),
            "single" => Ok(LaneMode::Single),
            "external" => Ok(LaneMode::External),
            other => Err(format!(
                "unknown lane mode `{other}` (threads | single | external)"
            )),
        }
    }
}

/// The lanes, in priority order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LaneId {
    /// Proprio and learning adoption, at the base rate (the caller's thread).
    Proprio,
    /// Decode, backbone, head inference, keyframes, footprints, masks, head jobs.
    Perception,
    /// Clouds into the voxel map, 2.5-D cut and A*.
    Map,
}

impl LaneId {
    pub fn name(self) -> &'static str {
        match self {
            LaneId::Proprio => "proprio",
            LaneId::Perception => "perception",
            LaneId::Map => "map",
        }
    }
}

thread_local! {
    static CURRENT_LANE: Cell<Option<LaneId>> = const { Cell::new(None) };
    static IN_BACKBONE: Cell<bool> = const { Cell::new(false) };
}

/// The lane the calling thread runs (`None`: not a lane thread). Allocation-free, so a
/// counting allocator may call it.
pub fn current_lane() -> Option<LaneId> {
    CURRENT_LANE.try_with(Cell::get).ok().flatten()
}

/// Whether the calling thread is inside a backbone inference (tract allocates there; its
/// allocations are bounded per inference and never on the proprioceptive lane).
pub fn in_backbone() -> bool {
    IN_BACKBONE.try_with(Cell::get).unwrap_or(false)
}

/// Runs `f` marked as a backbone inference ([`in_backbone`]).
pub fn backbone_call<R>(f: impl FnOnce() -> R) -> R {
    let _ = IN_BACKBONE.try_with(|b| b.set(true));
    let r = f();
    let _ = IN_BACKBONE.try_with(|b| b.set(false));
    r
}

/// A lane's own figures (the `lanes` object of the `run` / `bench cycle` JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaneReport {
    /// Thread name (`caller` for the proprioceptive lane and in single mode).
    pub thread: String,
    /// Scheduling asked for and what became of it.
    pub priority: String,
    pub cpu: Option<usize>,
    /// Ticks run.
    pub cycles: u64,
    /// Ticks that started later than the lane's budget after they were due.
    pub late: u64,
    /// Ticks not run (live mode: the lane was behind) and commands dropped on a full queue.
    pub skipped: u64,
}

/// Counts a lane keeps besides its timing.
#[derive(Debug, Clone, Copy, Default)]
pub struct LaneCounts {
    pub cycles: u64,
    pub late: u64,
    pub skipped: u64,
}

/// What a lane's thread shares with the executive and with other lanes.
pub struct LaneShared {
    done: Mutex<u64>,
    cv: Condvar,
    error: Mutex<Option<RuntimeError>>,
    /// The lane's groups' timing (recorded by the lane, read by reports).
    pub timing: Mutex<Timing>,
    pub counts: Mutex<LaneCounts>,
    /// Cycle of the newest tick issued (live mode: a tick older than this is skipped).
    latest_tick: AtomicU64,
    mode: Mode,
}

impl LaneShared {
    /// Blocks until the lane has applied `n` commands.
    pub fn wait_done(&self, n: u64) {
        let mut done = self.done.lock();
        while *done < n {
            self.cv.wait(&mut done);
        }
    }

    /// Commands applied so far.
    pub fn done(&self) -> u64 {
        *self.done.lock()
    }

    /// The newest tick issued is after `cycle` (live mode skips a tick then).
    pub fn behind(&self, cycle: u64) -> bool {
        self.latest_tick.load(Ordering::Acquire) > cycle
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Counts one tick run (`late`: it started after its budget) or skipped.
    pub fn count_tick(&self, ran: bool, late: bool) {
        let mut c = self.counts.lock();
        if ran {
            c.cycles += 1;
            c.late += u64::from(late);
        } else {
            c.skipped += 1;
        }
    }

    fn applied(&self) {
        *self.done.lock() += 1;
        self.cv.notify_all();
    }

    fn fail(&self, e: RuntimeError) {
        self.error.lock().get_or_insert(e);
    }
}

/// The work of one lane: what it does with each command.
pub trait LaneGroup: Send + 'static {
    type Cmd: Send + 'static;
    fn handle(&mut self, cmd: Self::Cmd, shared: &LaneShared) -> Result<(), RuntimeError>;
    /// Whether `cmd` can be applied without waiting for another lane (a stepped lane holds
    /// it back until then instead of blocking the host's task).
    fn ready(&self, _cmd: &Self::Cmd, _shared: &LaneShared) -> bool {
        true
    }
    /// The time (s) a tick runs at (`None` for other commands): a host stepping a lane up to
    /// a time applies no tick after it.
    fn tick_time(cmd: &Self::Cmd) -> Option<f64>;
}

/// The handle a host's task steps an external lane with ([`LaneMode::External`]).
pub struct LaneStepper<G: LaneGroup> {
    group: Arc<Mutex<G>>,
    shared: Arc<LaneShared>,
    rx: Receiver<G::Cmd>,
    held: Arc<Mutex<Option<G::Cmd>>>,
}

impl<G: LaneGroup> Clone for LaneStepper<G> {
    fn clone(&self) -> Self {
        LaneStepper {
            group: self.group.clone(),
            shared: self.shared.clone(),
            rx: self.rx.clone(),
            held: self.held.clone(),
        }
    }
}

impl<G: LaneGroup> LaneStepper<G> {
    /// Applies every queued command, stopping early at one that needs another lane to be
    /// stepped first (kept for the next call). Returns how many were applied; an error a
    /// command met stays with the lane and is reported by the executive's next call.
    pub fn step(&self) -> Result<usize, RuntimeError> {
        self.step_until(f64::INFINITY)
    }

    /// As [`LaneStepper::step`], applying no tick that runs after `until` (s, the log's clock).
    pub fn step_until(&self, until: f64) -> Result<usize, RuntimeError> {
        let mut held = self.held.lock();
        let mut n = 0;
        loop {
            let Some(cmd) = held.take().or_else(|| self.rx.try_recv().ok()) else {
                break;
            };
            let mut g = self.group.lock();
            let later = G::tick_time(&cmd).is_some_and(|t| t > until);
            if later || !g.ready(&cmd, &self.shared) {
                *held = Some(cmd);
                break;
            }
            let r = g.handle(cmd, &self.shared);
            drop(g);
            self.shared.applied();
            n += 1;
            if let Err(e) = r {
                self.shared.fail(e);
            }
        }
        Ok(n)
    }

    /// Until `done()` holds: steps the lane on the calling thread, or, when nothing could be
    /// applied here, waits for another task stepping it (or the lane it waits on) to make
    /// progress. A lane that makes none for [`STALL`] is stuck: its host never steps what it
    /// waits for.
    pub fn step_or_wait(&self, lane: LaneId, done: &dyn Fn() -> bool) -> Result<(), RuntimeError> {
        let start = Instant::now();
        let before = self.shared.done();
        while !done() && self.step()? == 0 && self.shared.done() == before {
            if start.elapsed() > STALL {
                return Err(RuntimeError::LaneFull { lane: lane.name() });
            }
            std::thread::sleep(std::time::Duration::from_micros(100));
        }
        Ok(())
    }
}

/// How long a caller waits for an external lane that makes no progress.
pub const STALL: std::time::Duration = std::time::Duration::from_secs(2);

/// Thread placement of a lane.
#[derive(Debug, Clone, Copy, Default)]
pub struct LanePolicy {
    pub nice: i32,
    pub cpu: Option<usize>,
}

/// One lane: its group, its queue and, in [`LaneMode::Threads`], its thread.
pub struct Lane<G: LaneGroup> {
    id: LaneId,
    group: Arc<Mutex<G>>,
    shared: Arc<LaneShared>,
    tx: Option<Sender<G::Cmd>>,
    issued: u64,
    thread: Option<JoinHandle<()>>,
    stepper: Option<LaneStepper<G>>,
    policy: LanePolicy,
    priority_note: String,
}

impl<G: LaneGroup> Lane<G> {
    /// A lane running `group`; `capacity` bounds its command queue.
    pub fn spawn(
        id: LaneId,
        group: G,
        mode: LaneMode,
        adoption: Mode,
        timing: Timing,
        capacity: usize,
        policy: LanePolicy,
    ) -> Result<Self, RuntimeError> {
        let shared = Arc::new(LaneShared {
            done: Mutex::new(0),
            cv: Condvar::new(),
            error: Mutex::new(None),
            timing: Mutex::new(timing),
            counts: Mutex::new(LaneCounts::default()),
            latest_tick: AtomicU64::new(0),
            mode: adoption,
        });
        let group = Arc::new(Mutex::new(group));
        let mut lane = Lane {
            id,
            group,
            shared,
            tx: None,
            issued: 0,
            thread: None,
            stepper: None,
            policy,
            priority_note: "caller's thread".into(),
        };
        if mode == LaneMode::External {
            let (tx, rx) = bounded::<G::Cmd>(capacity.max(1));
            lane.stepper = Some(LaneStepper {
                group: lane.group.clone(),
                shared: lane.shared.clone(),
                rx,
                held: Arc::new(Mutex::new(None)),
            });
            lane.tx = Some(tx);
            lane.priority_note = "the host's task".into();
        }
        if mode == LaneMode::Threads {
            let (tx, rx) = bounded::<G::Cmd>(capacity.max(1));
            let (g, s) = (lane.group.clone(), lane.shared.clone());
            let (note_tx, note_rx) = bounded::<String>(1);
            let thread = std::thread::Builder::new()
                .name(format!("cotrate-{}", id.name()))
                .spawn(move || {
                    let note = crate::timing::apply_lane_policy(policy.nice, policy.cpu);
                    let _ = note_tx.send(note);
                    let _ = CURRENT_LANE.try_with(|c| c.set(Some(id)));
                    lane_loop(&g, &s, &rx);
                })
                .map_err(|e| RuntimeError::LaneGone {
                    lane: id.name(),
                    cause: e.to_string(),
                })?;
            lane.priority_note = note_rx.recv().unwrap_or_else(|_| "unknown".into());
            lane.tx = Some(tx);
            lane.thread = Some(thread);
        }
        Ok(lane)
    }

    pub fn id(&self) -> LaneId {
        self.id
    }

    /// The stepping handle of an external lane (`None` in the other modes).
    pub fn stepper(&self) -> Option<LaneStepper<G>> {
        self.stepper.clone()
    }

    /// Hands `cmd` to the lane. Deterministic mode waits on a full queue; live mode drops the
    /// command instead (counted in `skipped`) and returns false.
    pub fn send(&mut self, cmd: G::Cmd) -> Result<bool, RuntimeError> {
        let Some(tx) = &self.tx else {
            let r = self.group.lock().handle(cmd, &self.shared);
            self.issued += 1;
            self.shared.applied();
            r?;
            return Ok(true);
        };
        let sent = match (self.shared.mode, &self.stepper) {
            // A full external queue in deterministic mode: the caller applies the backlog.
            (Mode::Deterministic, Some(stepper)) => {
                let mut cmd = cmd;
                loop {
                    match tx.try_send(cmd) {
                        Ok(()) => break Ok(true),
                        Err(TrySendError::Full(c)) => {
                            stepper.step_or_wait(self.id, &|| !tx.is_full())?;
                            cmd = c;
                        }
                        Err(TrySendError::Disconnected(_)) => break Err(()),
                    }
                }
            }
            (Mode::Deterministic, None) => tx.send(cmd).map(|_| true).map_err(|_| ()),
            (Mode::Live, _) => match tx.try_send(cmd) {
                Ok(()) => Ok(true),
                Err(TrySendError::Full(_)) => Ok(false),
                Err(TrySendError::Disconnected(_)) => Err(()),
            },
        };
        match sent {
            Ok(true) => {
                self.issued += 1;
                self.take_error()?;
                Ok(true)
            }
            Ok(false) => {
                self.shared.counts.lock().skipped += 1;
                Ok(false)
            }
            Err(()) => Err(self.gone()),
        }
    }

    /// Marks `cycle` as the newest tick issued (before sending it).
    pub fn note_tick(&self, cycle: u64) {
        self.shared.latest_tick.store(cycle, Ordering::Release);
    }

    /// Commands issued so far (a consumer waits for the lane to have applied this many).
    pub fn issued(&self) -> u64 {
        self.issued
    }

    pub fn shared(&self) -> &Arc<LaneShared> {
        &self.shared
    }

    /// Waits until the lane has applied every command issued, then reports its error, if any.
    /// An external lane is stepped here, on the caller's thread.
    pub fn sync(&self) -> Result<(), RuntimeError> {
        if let Some(stepper) = &self.stepper {
            while self.shared.done() < self.issued {
                let issued = self.issued;
                stepper.step_or_wait(self.id, &|| self.shared.done() >= issued)?;
            }
        }
        if let Some(t) = &self.thread {
            if t.is_finished() && self.shared.done() < self.issued {
                return Err(self.gone());
            }
            self.shared.wait_done(self.issued);
        }
        self.take_error()
    }

    /// The first error the lane met since the last call.
    pub fn take_error(&self) -> Result<(), RuntimeError> {
        match self.shared.error.lock().take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The group, once the lane is idle ([`Lane::sync`] first for a deterministic view).
    pub fn lock(&self) -> MutexGuard<'_, G> {
        self.group.lock()
    }

    /// The group if the lane is not inside a command right now (live readers never wait).
    pub fn try_lock(&self) -> Option<MutexGuard<'_, G>> {
        self.group.try_lock()
    }

    /// The part `part` picks of the group, once the lane has applied everything issued.
    pub fn synced<U>(
        &self,
        part: fn(&mut G) -> &mut U,
    ) -> Result<MappedMutexGuard<'_, U>, RuntimeError> {
        self.sync()?;
        Ok(MutexGuard::map(self.group.lock(), part))
    }

    /// The part `part` picks of the group, if the lane is idle right now.
    pub fn try_view<U>(&self, part: fn(&mut G) -> &mut U) -> Option<MappedMutexGuard<'_, U>> {
        Some(MutexGuard::map(self.group.try_lock()?, part))
    }

    pub fn report(&self) -> LaneReport {
        let c = *self.shared.counts.lock();
        LaneReport {
            thread: match (&self.thread, &self.stepper) {
                (Some(t), _) => t.thread().name().unwrap_or("lane").to_string(),
                (None, Some(_)) => "host".into(),
                (None, None) => "caller".into(),
            },
            priority: self.priority_note.clone(),
            cpu: self.policy.cpu,
            cycles: c.cycles,
            late: c.late,
            skipped: c.skipped,
        }
    }

    fn gone(&self) -> RuntimeError {
        RuntimeError::LaneGone {
            lane: self.id.name(),
            cause: "its thread stopped".into(),
        }
    }
}

impl<G: LaneGroup> Drop for Lane<G> {
    fn drop(&mut self) {
        self.tx = None; // closes the queue: the thread ends after the last command
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn lane_loop<G: LaneGroup>(group: &Mutex<G>, shared: &LaneShared, rx: &Receiver<G::Cmd>) {
    while let Ok(cmd) = rx.recv() {
        let r = group.lock().handle(cmd, shared);
        if let Err(e) = r {
            shared.fail(e);
        }
        shared.applied();
    }
}

/// Records a tick's lateness (`due` to now) and its execution from now on, for group `g`.
pub struct TickTimer {
    start: Option<Instant>,
    due: Option<Instant>,
}

impl TickTimer {
    pub fn begin(shared: &LaneShared, due: Option<Instant>) -> Self {
        let start = shared.timing.lock().start();
        TickTimer { start, due }
    }

    /// Ends group `g`'s section of `cycle` (`waited_ns` of it blocked on a trainer); true
    /// if it started later than the group's budget after it was due.
    pub fn end(self, shared: &LaneShared, g: usize, cycle: u64, waited_ns: u64) -> bool {
        let mut t = shared.timing.lock();
        let late = t.record_late(g, self.start, self.due);
        t.stop_waited(g, self.start, cycle, waited_ns);
        late
    }
}

/// A printable table of the lanes' reports.
pub fn table(lanes: &std::collections::BTreeMap<String, LaneReport>) -> String {
    let mut s = format!(
        "{:<11} {:<20} {:>9} {:>7} {:>8} {:>5}  priority\n",
        "lane", "thread", "cycles", "late", "skipped", "cpu"
    );
    for (name, r) in lanes {
        let cpu = r.cpu.map_or("any".to_string(), |c| c.to_string());
        s += &format!(
            "{:<11} {:<20} {:>9} {:>7} {:>8} {:>5}  {}\n",
            name, r.thread, r.cycles, r.late, r.skipped, cpu, r.priority
        );
    }
    s
}

/// Preallocated buffers that travel to a lane inside commands and come back empty, so large
/// inputs (camera frames, point clouds) cross lanes without allocating.
pub struct BufferPool<T> {
    free: Receiver<Box<T>>,
    back: Sender<Box<T>>,
}

impl<T: Send + 'static> BufferPool<T> {
    /// `n` buffers made by `make`.
    pub fn new(n: usize, make: impl Fn() -> Box<T>) -> Self {
        let (back, free) = bounded(n.max(1));
        for _ in 0..n.max(1) {
            let _ = back.send(make());
        }
        BufferPool { free, back }
    }

    /// Where the lane returns a buffer once it has used it.
    pub fn returner(&self) -> Sender<Box<T>> {
        self.back.clone()
    }

    /// A free buffer for `lane`: deterministic mode waits for one (stepping an external lane
    /// on the caller's thread when its host has not); live mode returns `None` when the
    /// lane holds them all (counted in its `skipped`).
    pub fn take<G: LaneGroup>(&self, lane: &Lane<G>) -> Result<Option<Box<T>>, RuntimeError> {
        let buf = match (lane.shared.mode, &lane.stepper) {
            (Mode::Live, _) => self.free.try_recv().ok(),
            (Mode::Deterministic, None) => self.free.recv().ok(),
            (Mode::Deterministic, Some(stepper)) => loop {
                if let Ok(b) = self.free.try_recv() {
                    break Some(b);
                }
                stepper.step_or_wait(lane.id, &|| !self.free.is_empty())?;
            },
        };
        if buf.is_none() {
            lane.shared.count_tick(false, false);
        }
        Ok(buf)
    }
}

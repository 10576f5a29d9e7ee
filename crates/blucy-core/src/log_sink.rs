//! Where a run's log rows go once a [`LogBlock`] holds them: into the metrics and the log's columns, on
//! the run's own thread ([`HereSink`]) or on a thread beside it ([`ThreadSink`] and [`take_blocks`]).
//!
//! The second thread takes the log's share of a run off the closed loop's path: the metrics' sums over
//! every row and the columns' writes (9.4 MB in Case 1, each page faulted in where it is first written).
//! The run hands it full blocks over a channel and takes empty ones back, a fixed pool of them circulating,
//! so nothing is allocated after the start. Both sinks add the same rows, in the same order, with the same
//! operations: the log and the metrics are the same to the bit.
//!
//! The run's thread makes no system call to hand a group over: the other thread looks for full groups
//! itself, sleeping [`POLL`] between looks, and is woken only when the run ends. (Woken by the run for
//! every group, the wake-up's system call and the interrupt it sends to the other CPU cost the run about
//! 4 µs each on a virtual machine, some 1.5 % of a Case 1 run.) The groups' blocks are kept for the next
//! run ([`take_group`], [`give_back`]): a run neither allocates them nor clears their 56 KB each.

use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError};
use std::sync::Mutex;
use std::time::Duration;

use crate::log::{Log, LogBlock, LogColumnSet};
use crate::metrics::MetricsStream;

/// A place for log rows: hands out a [`LogBlock`] with room for one more row.
pub(crate) trait RowSink {
    /// A block with room for a row at least (the rows of a full one are taken first).
    fn block(&mut self) -> &mut LogBlock;
}

/// The rows' metrics and columns, made on the run's thread as each block fills.
pub(crate) struct HereSink {
    block: Box<LogBlock>,
    log: Log,
    metrics: MetricsStream,
}

impl HereSink {
    /// Rows into `log` and `metrics` (the block gathers the columns `log` stores, [`Log::unstored`]).
    pub(crate) fn new(log: Log, metrics: MetricsStream) -> Self {
        let mut block = LogBlock::boxed();
        block.set_skip(log.unstored());
        Self { block, log, metrics }
    }

    /// Takes the rows gathered and gives the log and the metrics.
    pub(crate) fn finish(mut self) -> (Log, MetricsStream) {
        take(&mut self.block, &mut self.log, &mut self.metrics);
        (self.log, self.metrics)
    }
}

impl RowSink for HereSink {
    #[inline]
    fn block(&mut self) -> &mut LogBlock {
        if self.block.len() == LogBlock::ROWS {
            take(&mut self.block, &mut self.log, &mut self.metrics);
        }
        &mut self.block
    }
}

/// The rows of `block` added to `metrics` and appended to `log`, in order; `block` emptied.
#[inline]
fn take(block: &mut LogBlock, log: &mut Log, metrics: &mut MetricsStream) {
    metrics.add_block(block);
    block.append_to(log);
}

/// Blocks handed from a [`ThreadSink`] to [`take_blocks`] and back together, [`GROUP`] of them: the other
/// thread is woken once for each group (a wake-up costs the run a system call, and on a virtual machine
/// more), and sleeps between them.
pub(crate) type BlockGroup = Vec<Box<LogBlock>>;

/// Blocks in a [`BlockGroup`]: 256 rows, about 0.2 ms of a Case 1 run.
pub(crate) const GROUP: usize = 4;

/// How long the other thread sleeps between two looks for full groups: about a fifth of the time a run
/// takes to fill one, with two more groups in circulation to fill while it sleeps.
pub(crate) const POLL: Duration = Duration::from_micros(200);

/// Groups kept from finished runs for the next ones ([`take_group`], [`give_back`]).
static KEPT: Mutex<Vec<BlockGroup>> = Mutex::new(Vec::new());

/// Groups [`KEPT`] holds at most: those of two runs at a time (about 1.3 MB).
const KEPT_MAX: usize = 6;

/// A group of [`GROUP`] empty blocks, each leaving out the columns of `skip` ([`LogBlock::set_skip`]): one
/// kept from a finished run ([`give_back`]) if there is one, else a new one. The rows a kept block held
/// are never read: a row's columns are all written before it is read, and the columns of `skip` are
/// neither written nor read.
pub(crate) fn take_group(skip: LogColumnSet) -> BlockGroup {
    let kept = KEPT.lock().ok().and_then(|mut k| k.pop());
    let mut group = kept.unwrap_or_else(|| (0..GROUP).map(|_| LogBlock::boxed()).collect());
    for b in &mut group {
        b.clear();
        b.set_skip(skip);
    }
    group
}

/// Keeps `group` for a later run ([`take_group`]), if fewer than [`KEPT_MAX`] are kept.
pub(crate) fn give_back(group: BlockGroup) {
    if let Ok(mut kept) = KEPT.lock() {
        if kept.len() < KEPT_MAX && group.len() == GROUP {
            kept.push(group);
        }
    }
}

/// Rows handed to another thread ([`take_blocks`]) a group of blocks at a time.
pub(crate) struct ThreadSink {
    /// The blocks being filled: those before `at` are full.
    group: BlockGroup,
    at: usize,
    /// A block for the case that cannot arise (`at` beyond the group), made only if it does.
    spare: Option<Box<LogBlock>>,
    full: SyncSender<BlockGroup>,
    empty: Receiver<BlockGroup>,
}

impl ThreadSink {
    /// Fills `group`, then the empty groups that come back on `empty`, and sends each full one on `full`.
    pub(crate) fn new(group: BlockGroup, full: SyncSender<BlockGroup>, empty: Receiver<BlockGroup>) -> Self {
        Self { group, at: 0, spare: None, full, empty }
    }

    /// Sends the full group and takes an empty one (waits for one only if the other thread has every
    /// other group).
    fn hand_over(&mut self) {
        self.at = 0;
        match self.empty.try_recv().or_else(|_| self.empty.recv()) {
            Ok(empty) => {
                let full = core::mem::replace(&mut self.group, empty);
                // The channel has room for every group of the pool: it never waits. It fails only if the
                // other thread has gone, with the rows.
                let _ = self.full.try_send(full);
            }
            // The other thread has gone (only with a panic, which its join hands on): its rows are lost
            // anyway, go on in these blocks.
            Err(_) => self.group.iter_mut().for_each(|b| b.clear()),
        }
    }

    /// Sends the rows gathered and closes the channel (the other thread finishes once it has looked at
    /// it again: wake it, [`std::thread::Thread::unpark`]); keeps the empty groups for a later run.
    pub(crate) fn finish(self) {
        let _ = self.full.try_send(self.group);
        self.empty.try_iter().for_each(give_back);
    }
}

impl RowSink for ThreadSink {
    #[inline]
    fn block(&mut self) -> &mut LogBlock {
        if self.group.get(self.at).is_some_and(|b| b.len() == LogBlock::ROWS) {
            self.at += 1;
            if self.at >= self.group.len() {
                self.hand_over();
            }
        }
        if let Some(b) = self.group.get_mut(self.at) {
            b
        } else {
            // Not reached: `at` is within the group.
            let spare = self.spare.get_or_insert_with(LogBlock::boxed);
            spare.clear();
            spare
        }
    }
}

/// The other thread of a [`ThreadSink`]: the blocks of each group received on `full` added to `metrics`
/// and appended to `log`, in order, then the group sent back empty on `empty`, until the sink closes; gives
/// the log and the metrics. It looks for full groups every [`POLL`] (or when unparked) and sleeps in
/// between, so the sink never has to wake it.
pub(crate) fn take_blocks(
    full: &Receiver<BlockGroup>,
    empty: &SyncSender<BlockGroup>,
    mut log: Log,
    mut metrics: MetricsStream,
) -> (Log, MetricsStream) {
    loop {
        match full.try_recv() {
            Ok(mut group) => {
                for block in &mut group {
                    take(block, &mut log, &mut metrics);
                }
                // The sink has gone once the run has finished: the group is kept for a later run.
                if let Err(TrySendError::Disconnected(group) | TrySendError::Full(group)) = empty.try_send(group) {
                    give_back(group);
                }
            }
            Err(TryRecvError::Empty) => std::thread::park_timeout(POLL),
            Err(TryRecvError::Disconnected) => break,
        }
    }
    (log, metrics)
}

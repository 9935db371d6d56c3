//! A live stream's small chunks coalesced before they reach a file.
//!
//! A viewer watching a run gets each entity's rows every [`super::LIVE_PERIOD`], a chunk
//! per entity each time; the file beside it needs none of that latency, and every chunk costs
//! the file writer its own encoding and an entry in the `.rrd`'s index (Experiment 1 watched
//! live wrote 27 000 chunks, 3.7× file-only's bytes, and its file writer took 41 % of the run).
//! [`CoalescingSink`] merges each entity's consecutive chunks and hands the file one chunk per
//! [`ROWS`] rows or [`BYTES`] bytes, as a file-only run's columns and batcher would.

use rerun::log::{Chunk, LogMsg};
use rerun::sink::{LogSink, SinkFlushError};
use std::collections::BTreeMap;
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::Duration;

/// Rows a coalesced chunk gathers before it goes to the file (a file-only run's column flush,
/// `columns::FLUSH_ROWS`).
pub const ROWS: usize = super::columns::FLUSH_ROWS;

/// Bytes of arrow data a coalesced chunk gathers before it goes to the file (the SDK's default
/// batcher's `flush_num_bytes`, what a file-only run's camera images are cut at).
pub const BYTES: usize = 1 << 20;

/// One entity's rows so far.
struct Pending {
    chunk: Chunk,
    bytes: usize,
    store: rerun::external::re_log_types::StoreId,
}

/// A sink that coalesces the temporal chunks it is sent, per entity, before its inner sink
/// (a file) gets them; everything else goes through at once. Flushing or dropping it hands
/// the inner sink what it holds first. The SDK flushes its sinks on every `flush_async` as
/// well, which the workbench calls after each command (`Telemetry::send_now`): the file then
/// gets what was pending, one chunk per entity, at the pace of a person's clicks.
pub struct CoalescingSink<S: LogSink> {
    inner: S,
    /// Each entity's rows not yet in the file, in entity order (so that what a flush forwards
    /// comes in the same order on every run).
    pending: Mutex<BTreeMap<rerun::EntityPath, Pending>>,
}

impl<S: LogSink> CoalescingSink<S> {
    /// Coalesce in front of `inner`.
    pub fn new(inner: S) -> Self {
        Self {
            inner,
            pending: Mutex::new(BTreeMap::new()),
        }
    }

    fn forward(&self, pending: Pending) {
        match pending.chunk.to_arrow_msg() {
            Ok(msg) => self.inner.send(LogMsg::ArrowMsg(pending.store, msg)),
            // A chunk the SDK built and the merge kept consistent always encodes; were one not
            // to, losing it silently would be worse than this one log line.
            Err(error) => warn_unencodable(&pending.chunk, &error),
        }
    }

    /// The pending rows (a panic elsewhere while they were held leaves them as they were).
    fn held(&self) -> MutexGuard<'_, BTreeMap<rerun::EntityPath, Pending>> {
        self.pending.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn forward_all(&self) {
        let drained = std::mem::take(&mut *self.held());
        for pending in drained.into_values() {
            self.forward(pending);
        }
    }

    /// Merge `chunk` into its entity's pending rows; what is due for the file.
    fn merge(
        &self,
        store: rerun::external::re_log_types::StoreId,
        chunk: Chunk,
        bytes: usize,
    ) -> Vec<Pending> {
        let mut due = Vec::new();
        let mut pending = self.held();
        let path = chunk.entity_path().clone();
        let incoming = Pending {
            chunk,
            bytes,
            store,
        };
        let merged = match pending.remove(&path) {
            None => incoming,
            Some(held) => {
                let joined = (held.store == incoming.store
                    && held.chunk.concatenable(&incoming.chunk))
                .then(|| Chunk::concat_and_sort(&held.chunk, &incoming.chunk).ok())
                .flatten();
                match joined {
                    Some(chunk) => Pending {
                        chunk,
                        bytes: held.bytes + incoming.bytes,
                        store: incoming.store,
                    },
                    None => {
                        due.push(held);
                        incoming
                    }
                }
            }
        };
        if merged.chunk.num_rows() >= ROWS || merged.bytes >= BYTES {
            due.push(merged);
        } else {
            pending.insert(path, merged);
        }
        due
    }
}

fn warn_unencodable(chunk: &Chunk, error: &rerun::log::ChunkError) {
    eprintln!(
        "warning: a coalesced chunk of {} could not be encoded for the file: {error}",
        chunk.entity_path()
    );
}

impl<S: LogSink> LogSink for CoalescingSink<S> {
    fn send(&self, msg: LogMsg) {
        let LogMsg::ArrowMsg(store, arrow) = &msg else {
            return self.inner.send(msg);
        };
        let chunk = match Chunk::from_arrow_msg(arrow) {
            Ok(chunk) if !chunk.is_static() => chunk,
            _ => return self.inner.send(msg),
        };
        let bytes = arrow.batch.get_array_memory_size();
        for due in self.merge(store.clone(), chunk, bytes) {
            self.forward(due);
        }
    }

    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        self.forward_all();
        self.inner.flush_blocking(timeout)
    }

    fn default_batcher_config(&self) -> rerun::log::ChunkBatcherConfig {
        self.inner.default_batcher_config()
    }

    fn defers_finalization_to_shutdown(&self) -> bool {
        self.inner.defers_finalization_to_shutdown()
    }
}

impl<S: LogSink> Drop for CoalescingSink<S> {
    fn drop(&mut self) {
        self.forward_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rerun::sink::CallbackSink;
    use std::sync::Arc;

    /// 100 sends of 7 rows of one entity, as a live run's columns: the file gets them in
    /// ⌈700/ROWS⌉ chunks of ROWS rows (the last the rest), every row once and in order, and the
    /// static chunk of another entity as it was sent.
    #[test]
    fn small_chunks_reach_the_file_as_few_large_ones_with_every_row_in_order() {
        let received: Arc<Mutex<Vec<LogMsg>>> = Arc::default();
        let into = received.clone();
        let file = CallbackSink::new(move |msgs: &[LogMsg]| {
            into.lock().expect("lock").extend_from_slice(msgs);
        });
        let sinks: Vec<Box<dyn LogSink>> = vec![Box::new(CoalescingSink::new(file))];
        let rec = rerun::RecordingStreamBuilder::new("coalesce")
            .set_sinks(sinks)
            .expect("stream");
        rec.log_static("marker", &rerun::Points3D::new([[0.0, 0.0, 0.0]]))
            .expect("static");
        let (sends, rows) = (100_i64, 7_i64);
        for send in 0..sends {
            let steps: Vec<i64> = (send * rows..(send + 1) * rows).collect();
            let values: Vec<f64> = steps.iter().map(|&s| s as f64).collect();
            rec.send_columns(
                "signals/x",
                [rerun::TimeColumn::new_sequence("step", steps)],
                rerun::Scalars::new(values)
                    .columns_of_unit_batches()
                    .expect("columns"),
            )
            .expect("send");
        }
        rec.flush_blocking().expect("flush");
        drop(rec);
        let chunks: Vec<Chunk> = received
            .lock()
            .expect("lock")
            .iter()
            .filter_map(|msg| match msg {
                LogMsg::ArrowMsg(_, arrow) => Chunk::from_arrow_msg(arrow).ok(),
                _ => None,
            })
            .collect();
        let of = |path: &str| {
            chunks
                .iter()
                .filter(|c| c.entity_path() == &rerun::EntityPath::from(path))
                .collect::<Vec<_>>()
        };
        let x = of("signals/x");
        let total = (sends * rows) as usize;
        assert_eq!(
            x.len(),
            total.div_ceil(ROWS),
            "{:?}",
            x.iter().map(|c| c.num_rows()).collect::<Vec<_>>()
        );
        assert!(x[..x.len() - 1].iter().all(|c| c.num_rows() >= ROWS));
        let steps: Vec<i64> = x
            .iter()
            .flat_map(|c| {
                c.timelines()
                    .values()
                    .find(|t| t.name() == "step")
                    .expect("the step timeline")
                    .times_raw()
                    .to_vec()
            })
            .collect();
        assert_eq!(steps, (0..sends * rows).collect::<Vec<_>>());
        let marker = of("marker");
        assert_eq!(marker.len(), 1);
        assert!(marker[0].is_static());
    }
}

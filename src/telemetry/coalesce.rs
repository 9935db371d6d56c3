//! A live stream's small chunks coalesced before they reach a file.
//!
//! A viewer watching a run gets each entity's rows every [`super::LIVE_PERIOD`], a chunk
//! per entity each time; the file beside it needs none of that latency, and every chunk costs
//! the file writer its own encoding and an entry in the `.rrd`'s index (Experiment 1 watched
//! live wrote 27 000 chunks, 3.7× file-only's bytes, and its file writer took 41 % of the run).
//! [`CoalescingSink`] merges each entity's consecutive chunks and hands the file one chunk per
//! [`ROWS`] rows or [`BYTES`] bytes, as a file-only run's columns and batcher would, or what an
//! entity has once the stream is [`SPAN`] steps past its first row or it has waited [`HOLD`] of
//! wall time: an entity that logs rarely (an event, the mode lane) reaches the file near its
//! time, not at the run's end, and a run killed loses no more than its last [`SPAN`] steps or
//! [`HOLD`].
//!
//! It merges the chunks as the SDK hands them to its sinks, Arrow record batches, without
//! decoding them back into chunks: two batches of one entity with the same columns join when
//! every column the chunk format marks sorted (the row ids, each timeline) stays sorted across
//! the seam, and the joined batch keeps the first one's chunk id. Anything else (a static chunk,
//! new columns, a rewind's timeline going back) sends what is held first.

use re_sorbet::{ColumnKind, MetadataExt as _};
use rerun::external::arrow::array::{Array, Int64Array, RecordBatch, make_comparator};
use rerun::external::arrow::compute::{SortOptions, concat_batches};
use rerun::external::re_log_types::{ArrowMsg, StoreId};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};
use std::collections::BTreeMap;
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

/// Rows a coalesced chunk gathers before it goes to the file (a file-only run's column flush,
/// `columns::FLUSH_ROWS`).
pub const ROWS: usize = super::columns::FLUSH_ROWS;

/// Bytes of arrow data a coalesced chunk gathers before it goes to the file (the SDK's default
/// batcher's `flush_num_bytes`, what a file-only run's camera images are cut at).
pub const BYTES: usize = 1 << 20;

/// The longest an entity's rows wait for the file, in wall time. The file of a live run needs
/// no latency, only its rows near their time; at the fastest pace an entity with a row every
/// step fills [`ROWS`] long before this, and Experiment 1's whole run takes less.
pub const HOLD: Duration = Duration::from_secs(2);

/// The most steps the stream goes past an entity's first held row before the file gets its rows
/// (on the [`super::STEP`] timeline): an entity with a row per camera frame (four steps) fills
/// [`ROWS`] rows in that span, so only the entities that log more rarely are cut by it.
pub const SPAN: i64 = 4 * ROWS as i64;

/// The chunk format's mark of a sorted column (`re_sorbet` writes and reads it as this literal;
/// it has no constant for it).
const IS_SORTED: &str = "rerun:is_sorted";

/// One entity's rows so far: consecutive batches that join.
struct Pending {
    store: StoreId,
    /// The first batch's chunk id, which the joined batch keeps (as its schema does).
    chunk_id: rerun::external::re_tuid::Tuid,
    batches: Vec<RecordBatch>,
    rows: usize,
    bytes: usize,
    /// When the first batch came.
    since: Instant,
    /// The first batch's first step, or the step the stream was at when it came (a batch
    /// logged without the step timeline, as the start-up checks are).
    first_step: i64,
}

impl Pending {
    fn new(store: StoreId, arrow: &ArrowMsg, stream_step: i64) -> Self {
        Self {
            store,
            chunk_id: arrow.chunk_id,
            batches: vec![arrow.batch.clone()],
            rows: arrow.batch.num_rows(),
            bytes: arrow.batch.get_array_memory_size(),
            since: Instant::now(),
            first_step: step_range(&arrow.batch).map_or(stream_step, |(first, _)| first),
        }
    }

    /// Whether `batch` can follow the held rows in one chunk.
    fn joins(&self, store: &StoreId, batch: &RecordBatch) -> bool {
        let Some(last) = self.batches.last() else {
            return false;
        };
        &self.store == store
            && last.schema_ref().fields() == batch.schema_ref().fields()
            && stays_sorted(last, batch)
    }

    fn push(&mut self, batch: RecordBatch) {
        self.rows += batch.num_rows();
        self.bytes += batch.get_array_memory_size();
        self.batches.push(batch);
    }

    /// The held rows as one message.
    fn into_message(self) -> Result<LogMsg, rerun::external::arrow::error::ArrowError> {
        let batch = match <[RecordBatch; 1]>::try_from(self.batches) {
            Ok([one]) => one,
            Err(batches) => concat_batches(batches[0].schema_ref(), &batches)?,
        };
        Ok(LogMsg::ArrowMsg(
            self.store,
            ArrowMsg {
                chunk_id: self.chunk_id,
                batch,
                on_release: None,
            },
        ))
    }
}

/// The first and the last step of a batch, when it has the step timeline.
fn step_range(batch: &RecordBatch) -> Option<(i64, i64)> {
    let column = batch.column_by_name(super::STEP)?;
    let steps = column.as_any().downcast_ref::<Int64Array>()?;
    let mut present = steps.iter().flatten();
    let first = present.next()?;
    Some((first, present.last().unwrap_or(first)))
}

/// Whether every column marked sorted stays sorted from `last`'s last row to `next`'s first
/// (columns the comparator cannot order do not join).
fn stays_sorted(last: &RecordBatch, next: &RecordBatch) -> bool {
    if last.num_rows() == 0 || next.num_rows() == 0 {
        return true;
    }
    let fields = last.schema_ref().fields();
    let mut sorted = (0..fields.len()).filter(|&i| fields[i].metadata().get_bool(IS_SORTED));
    sorted.all(|column| {
        let (before, after) = (last.column(column), next.column(column));
        make_comparator(before.as_ref(), after.as_ref(), SortOptions::default())
            .is_ok_and(|compare| !compare(before.len() - 1, 0).is_gt())
    })
}

/// The entity of a temporal batch (one with a timeline); none for a static one.
fn temporal_entity(batch: &RecordBatch) -> Option<&String> {
    let schema = batch.schema_ref();
    let temporal = schema
        .fields()
        .iter()
        .any(|field| matches!(ColumnKind::try_from(field.as_ref()), Ok(ColumnKind::Index)));
    temporal
        .then(|| {
            schema
                .metadata()
                .get(re_sorbet::metadata::SORBET_ENTITY_PATH)
        })
        .flatten()
}

/// A sink that coalesces the temporal chunks of the recording it is sent, per entity, before its
/// inner sink (a file) gets them; everything else (static chunks, the blueprint) goes through at
/// once. Flushing or dropping it hands the inner sink what it holds first. The SDK flushes its
/// sinks on every `flush_async` as well, which the workbench calls after each command
/// (`Telemetry::send_now`): the file then gets what was pending, one chunk per entity, at the
/// pace of a person's clicks.
pub struct CoalescingSink<S: LogSink> {
    inner: S,
    /// Each entity's rows not yet in the file, in entity order (so that what a flush forwards
    /// comes in the same order on every run).
    pending: Mutex<Held>,
    /// The longest rows are held ([`HOLD`] unless a test says otherwise).
    hold: Duration,
}

/// The rows held, and when they are next looked over for those held too long.
struct Held {
    entities: BTreeMap<String, Pending>,
    next_look: Instant,
    /// The step the stream is at: the last step of the last batch that had one (0 before any).
    front: i64,
}

impl<S: LogSink> CoalescingSink<S> {
    /// Coalesce in front of `inner`, holding no entity's rows longer than [`HOLD`].
    pub fn new(inner: S) -> Self {
        Self::holding(inner, HOLD)
    }

    /// Coalesce in front of `inner`, holding no entity's rows longer than `hold` (looked over
    /// every tenth of it).
    pub fn holding(inner: S, hold: Duration) -> Self {
        Self {
            inner,
            pending: Mutex::new(Held {
                entities: BTreeMap::new(),
                next_look: Instant::now() + hold / 10,
                front: 0,
            }),
            hold,
        }
    }

    fn forward(&self, entity: &str, pending: Pending) {
        match pending.into_message() {
            Ok(msg) => self.inner.send(msg),
            // Batches of one schema always concatenate; were two not to, losing their rows
            // silently would be worse than this one log line.
            Err(error) => eprintln!(
                "warning: the coalesced rows of {entity} could not be joined for the file: {error}"
            ),
        }
    }

    /// The pending rows (a panic elsewhere while they were held leaves them as they were).
    fn held(&self) -> MutexGuard<'_, Held> {
        self.pending.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn forward_all(&self) {
        let drained = std::mem::take(&mut self.held().entities);
        for (entity, pending) in drained {
            self.forward(&entity, pending);
        }
    }

    /// Join `arrow` to its entity's pending rows; what is due for the file: rows of other
    /// entities the stream is [`SPAN`] steps past or held [`HOLD`] first, then this entity's.
    fn merge(&self, entity: &str, store: &StoreId, arrow: &ArrowMsg) -> Vec<(String, Pending)> {
        let mut held = self.held();
        let mut due = Vec::new();
        let now = Instant::now();
        let front = step_range(&arrow.batch).map_or(held.front, |(_, last)| last);
        let looked_at = now >= held.next_look;
        let passed = |rows: &Pending| front.saturating_sub(rows.first_step) >= SPAN;
        let stale = |rows: &Pending| {
            passed(rows) || (looked_at && now.duration_since(rows.since) >= self.hold)
        };
        if looked_at {
            held.next_look = now + self.hold / 10;
        }
        held.front = front;
        if held.entities.values().any(stale) {
            let (stale, kept): (BTreeMap<_, _>, _) = std::mem::take(&mut held.entities)
                .into_iter()
                .partition(|(_, rows)| stale(rows));
            held.entities = kept;
            due.extend(stale);
        }
        let pending = &mut held.entities;
        let merged = match pending.remove(entity) {
            Some(mut rows) if rows.joins(store, &arrow.batch) => {
                rows.push(arrow.batch.clone());
                rows
            }
            Some(rows) => {
                due.push((entity.to_owned(), rows));
                Pending::new(store.clone(), arrow, front)
            }
            None => Pending::new(store.clone(), arrow, front),
        };
        if merged.rows >= ROWS || merged.bytes >= BYTES {
            due.push((entity.to_owned(), merged));
        } else {
            pending.insert(entity.to_owned(), merged);
        }
        due
    }
}

impl<S: LogSink> LogSink for CoalescingSink<S> {
    fn send(&self, msg: LogMsg) {
        // The blueprint goes through at once: the command that activates it goes to the file
        // as it comes, and must find the blueprint there before it.
        let LogMsg::ArrowMsg(store, arrow) = &msg else {
            return self.inner.send(msg);
        };
        let Some(entity) = temporal_entity(&arrow.batch).filter(|_| store.is_recording()) else {
            return self.inner.send(msg);
        };
        for (entity, due) in self.merge(entity, store, arrow) {
            self.forward(&entity, due);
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
    use rerun::log::Chunk;
    use rerun::sink::CallbackSink;
    use std::sync::Arc;

    /// Every message a stream that `log` logs to hands its sinks, in order.
    fn recorded(log: impl FnOnce(&rerun::RecordingStream)) -> Vec<LogMsg> {
        let (file, received) = collecting();
        let sinks: Vec<Box<dyn LogSink>> = vec![Box::new(file)];
        let rec = rerun::RecordingStreamBuilder::new("coalesce")
            .set_sinks(sinks)
            .expect("stream");
        log(&rec);
        rec.flush_blocking().expect("flush");
        drop(rec);
        received.lock().expect("lock").clone()
    }

    /// A sink that keeps what it gets, and what it got so far.
    fn collecting() -> (CallbackSink, Arc<Mutex<Vec<LogMsg>>>) {
        let received: Arc<Mutex<Vec<LogMsg>>> = Arc::default();
        let into = received.clone();
        let sink = CallbackSink::new(move |msgs: &[LogMsg]| {
            into.lock().expect("lock").extend_from_slice(msgs);
        });
        (sink, received)
    }

    /// Every message a file behind the coalescer gets from a stream that `log` logs to.
    fn through_coalescer(log: impl FnOnce(&rerun::RecordingStream)) -> Vec<LogMsg> {
        let (file, received) = collecting();
        let coalescer = CoalescingSink::new(file);
        for msg in recorded(log) {
            coalescer.send(msg);
        }
        coalescer.flush_blocking(Duration::MAX).expect("flush");
        received.lock().expect("lock").clone()
    }

    /// The entities of the temporal chunks among `msgs`, in order.
    fn temporal_entities(msgs: &[LogMsg]) -> Vec<String> {
        msgs.iter()
            .filter_map(|msg| match msg {
                LogMsg::ArrowMsg(_, arrow) => temporal_entity(&arrow.batch).cloned(),
                _ => None,
            })
            .collect()
    }

    /// An entity that logs once (the mode lane at a switch) reaches the file once its rows have
    /// waited the hold, while other entities go on logging: not before, and not only when the
    /// run ends.
    #[test]
    fn an_entity_that_logs_rarely_reaches_the_file_after_the_hold_not_at_the_end() {
        let msgs = recorded(|rec| {
            rec.set_time_sequence("step", 0);
            rec.log("events/mode", &rerun::TextLog::new("DMP -> IBVS"))
                .expect("log");
            rec.flush_blocking().expect("flush");
            for step in 0..12 {
                rec.set_time_sequence("step", step);
                rec.log("signals/x", &rerun::Scalars::single(step as f64))
                    .expect("log");
                rec.flush_blocking().expect("flush");
            }
        });
        let mode = "/events/mode";
        let sent = temporal_entities(&msgs);
        assert_eq!(sent.iter().filter(|e| *e == mode).count(), 1, "{sent:?}");
        let hold = Duration::from_millis(200);
        let (file, received) = collecting();
        let coalescer = CoalescingSink::holding(file, hold);
        let (mut mode_sent, mut mode_in_file) = (None, None);
        for msg in msgs {
            let is_mode = matches!(&msg, LogMsg::ArrowMsg(_, a)
                if temporal_entity(&a.batch).is_some_and(|e| e == mode));
            let before = Instant::now();
            coalescer.send(msg);
            if is_mode {
                mode_sent = Some(before);
            }
            if mode_in_file.is_none()
                && temporal_entities(&received.lock().expect("lock")).contains(&mode.to_owned())
            {
                mode_in_file = Some(Instant::now());
            }
            std::thread::sleep(hold / 4);
        }
        let (sent, in_file) = (
            mode_sent.expect("the mode lane sent"),
            mode_in_file.expect("the mode lane in the file before the end"),
        );
        assert!(
            in_file.duration_since(sent) >= hold,
            "in the file {:?} after it was sent",
            in_file.duration_since(sent)
        );
    }

    /// The same without a wall-time hold: the rarely logged entity reaches the file once the
    /// stream is [`SPAN`] steps past its row, at the fastest pace too, and not before; one logged
    /// before any step (the start-up checks) once the stream is [`SPAN`] steps past step 0.
    #[test]
    fn an_entity_that_logs_rarely_reaches_the_file_once_the_stream_is_a_span_past_it() {
        let (mode, sends, rows) = ("/events/mode", 300_i64, 7_i64);
        let msgs = recorded(|rec| {
            rec.log("events/startup", &rerun::TextLog::new("gains hold"))
                .expect("log");
            rec.flush_blocking().expect("flush");
            rec.set_time_sequence("step", 10);
            rec.log("events/mode", &rerun::TextLog::new("DMP -> IBVS"))
                .expect("log");
            rec.flush_blocking().expect("flush");
            for send in 0..sends {
                send_x(rec, send * rows..(send + 1) * rows);
            }
        });
        let (file, received) = collecting();
        let coalescer = CoalescingSink::holding(file, Duration::from_secs(3600));
        let mut front = None;
        for msg in msgs {
            if let LogMsg::ArrowMsg(_, arrow) = &msg
                && let Some((_, last)) = step_range(&arrow.batch)
            {
                front = Some(last);
            }
            coalescer.send(msg);
            if temporal_entities(&received.lock().expect("lock")).contains(&mode.to_owned()) {
                break;
            }
        }
        let front = front.expect("steps sent");
        assert!(
            (10 + SPAN..10 + SPAN + rows).contains(&front),
            "the mode lane reached the file with the stream at step {front}"
        );
        let file = temporal_entities(&received.lock().expect("lock"));
        assert!(file.contains(&"/events/startup".to_owned()), "{file:?}");
    }

    /// `signals/x` at `steps` as columns, as a live run sends them, each row's value its step.
    fn send_x(rec: &rerun::RecordingStream, steps: std::ops::Range<i64>) {
        let steps: Vec<i64> = steps.collect();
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

    /// What a file behind the coalescer gets when `signals/x` is sent each range of steps in
    /// turn (and a static marker first): its chunks, decoded as the viewer decodes them.
    fn file_after(sends: &[std::ops::Range<i64>]) -> Vec<Chunk> {
        let msgs = through_coalescer(|rec| {
            rec.log_static("marker", &rerun::Points3D::new([[0.0, 0.0, 0.0]]))
                .expect("static");
            for steps in sends {
                send_x(rec, steps.clone());
            }
        });
        msgs.iter()
            .filter_map(|msg| match msg {
                LogMsg::ArrowMsg(_, arrow) => Some(Chunk::from_arrow_msg(arrow).expect("chunk")),
                _ => None,
            })
            .collect()
    }

    fn of<'a>(chunks: &'a [Chunk], path: &str) -> Vec<&'a Chunk> {
        chunks
            .iter()
            .filter(|c| c.entity_path() == &rerun::EntityPath::from(path))
            .collect()
    }

    /// Whether a chunk's row ids and timelines are sorted, and say so (the viewer trusts what
    /// they say).
    fn sorted_as_it_says(chunk: &Chunk) -> bool {
        chunk.is_row_ids_sorted()
            && chunk.is_row_ids_sorted_uncached()
            && chunk
                .timelines()
                .values()
                .all(|t| t.is_sorted() && t.is_row_ids_sorted_uncached())
    }

    /// Each chunk's steps, in the file's order.
    fn steps(chunks: &[&Chunk]) -> Vec<Vec<i64>> {
        chunks
            .iter()
            .map(|c| {
                c.timelines()
                    .values()
                    .find(|t| t.name() == "step")
                    .expect("the step timeline")
                    .times_raw()
                    .to_vec()
            })
            .collect()
    }

    /// 100 sends of 7 rows of one entity, as a live run's columns: the file gets them in
    /// ⌈700/ROWS⌉ chunks of ROWS rows (the last the rest), every row once and in order, each
    /// chunk sorted as it says, and the static chunk of another entity as it was sent.
    #[test]
    fn small_chunks_reach_the_file_as_few_large_ones_with_every_row_in_order() {
        let (sends, rows) = (100_i64, 7_i64);
        let ranges: Vec<_> = (0..sends).map(|s| s * rows..(s + 1) * rows).collect();
        let chunks = file_after(&ranges);
        let x = of(&chunks, "signals/x");
        let total = (sends * rows) as usize;
        assert_eq!(
            x.len(),
            total.div_ceil(ROWS),
            "{:?}",
            x.iter().map(|c| c.num_rows()).collect::<Vec<_>>()
        );
        assert!(x[..x.len() - 1].iter().all(|c| c.num_rows() >= ROWS));
        assert!(x.iter().all(|c| sorted_as_it_says(c)));
        let all: Vec<i64> = steps(&x).concat();
        assert_eq!(all, (0..sends * rows).collect::<Vec<_>>());
        let marker = of(&chunks, "marker");
        assert_eq!(marker.len(), 1);
        assert!(marker[0].is_static());
    }

    /// A rewind sends steps the held ones have passed: they do not join them, so every chunk
    /// the file gets stays sorted on its timeline, and no row is lost.
    #[test]
    fn rows_that_go_back_in_time_start_a_chunk_of_their_own() {
        let chunks = file_after(&[0..7, 7..14, 3..10, 10..12]);
        let x = of(&chunks, "signals/x");
        assert_eq!(
            steps(&x),
            vec![(0..14).collect::<Vec<_>>(), (3..12).collect()]
        );
        assert!(x.iter().all(|c| sorted_as_it_says(c)));
    }

    /// A live run's file opens on its blueprint: the blueprint's chunks reach the file before
    /// the command that activates it (held back, the viewer activated an empty blueprint and
    /// showed no views).
    #[test]
    fn the_blueprint_reaches_the_file_before_its_activation() {
        let msgs = through_coalescer(|rec| {
            let (messages, activation) = super::super::blueprint::default_blueprint_messages(
                super::super::blueprint::Contents {
                    joints: true,
                    theory: true,
                },
            )
            .expect("blueprint");
            rec.send_blueprint(messages, activation);
        });
        let blueprint_chunks: Vec<usize> = (0..msgs.len())
            .filter(|&i| matches!(&msgs[i], LogMsg::ArrowMsg(store, _) if store.is_blueprint()))
            .collect();
        let activated = msgs
            .iter()
            .position(|m| matches!(m, LogMsg::BlueprintActivationCommand(_)))
            .expect("the activation");
        assert!(!blueprint_chunks.is_empty());
        assert!(
            blueprint_chunks.iter().all(|&i| i < activated),
            "blueprint chunks at {blueprint_chunks:?}, activation at {activated}"
        );
    }
}

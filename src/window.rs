//! The workbench's window (feature `gui`; part of the `dmp-ibvs` binary, not of the library, so
//! that only the binary links the viewer): the Rerun viewer, in-process, beside the control
//! panel. The simulation thread logs into the viewer through a `re_log_channel`, with no port and
//! no second process; `--save` tees the same stream into a file.

use dmp_ibvs::telemetry::{TelemetryError, WebServe, coalesced_file_sink, has_display};
use dmp_ibvs::workbench::interrupt::{Interrupt, watch_stop};
use dmp_ibvs::workbench::panel::Panel;
use dmp_ibvs::workbench::{
    Command, Handle, Options, RunState, Speed, Status, Workbench, WorkbenchError,
};
use re_viewer::external::re_log_channel::{self, LogSender, LogSource};
use re_viewer::external::{eframe, egui};
use rerun::sink::{LogSink, SinkFlushError};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How long the window waits, once the viewer has taken in everything sent to it, for it to
/// draw the newest data before the screenshot.
const SETTLE: Duration = Duration::from_millis(1500);

/// The longest the screenshot waits for the viewer to take in what was sent (a software
/// renderer ingests a fast run's backlog over seconds).
const INGEST: Duration = Duration::from_secs(120);

/// The longest a flush waits for the embedded viewer to take in what was sent to it.
const VIEWER_FLUSH: Duration = Duration::from_secs(1);

/// How long the window has, after Ctrl-C, to close by itself before the process is ended.
const CLOSE_GRACE: Duration = Duration::from_secs(2);

/// How long an ended process waits for the simulation thread to finish the recording.
const FINISH_TIMEOUT: Duration = Duration::from_secs(10);

/// The exit status of a process ended by Ctrl-C (128 + SIGINT).
const INTERRUPTED: i32 = 130;

/// What `dmp-ibvs gui` was asked for.
#[derive(Debug, Clone)]
pub struct WindowOptions {
    /// The scene to open.
    pub scene: PathBuf,
    /// Tee the recording into this `.rrd` file.
    pub save: Option<PathBuf>,
    /// Run to this simulated time as fast as it goes, write a screenshot of the window there
    /// and close.
    pub screenshot: Option<(PathBuf, f64)>,
    /// Also serve Rerun's web viewer and the stream (`--serve-web`).
    pub web: Option<WebServe>,
}

/// The window could not open or finish.
#[derive(Debug, thiserror::Error)]
pub enum WindowError {
    /// No display to open a window on.
    #[error(
        "gui needs a display (DISPLAY or WAYLAND_DISPLAY is unset); run it under a desktop or Xvfb, or use `run --save FILE.rrd`"
    )]
    NoDisplay,
    /// The `.rrd` file could not be created.
    #[error(transparent)]
    File(#[from] TelemetryError),
    /// The workbench did not start.
    #[error(transparent)]
    Workbench(#[from] WorkbenchError),
    /// The async runtime the viewer needs.
    #[error("cannot start the viewer's async runtime")]
    Runtime(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// eframe or the renderer failed.
    #[error("the window failed")]
    Window(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// The screenshot could not be written.
    #[error("{file}: cannot write the screenshot")]
    Screenshot {
        /// The file.
        file: PathBuf,
        /// Why.
        #[source]
        source: image::ImageError,
    },
    /// The run failed; the recording holds what happened up to then.
    #[error("the run failed: {0}")]
    Run(String),
    /// Ctrl-C closed the window.
    #[error("interrupted at t = {t:.3} s; the recording holds everything up to then")]
    Interrupted {
        /// Simulated time then, seconds.
        t: f64,
    },
    /// The run ended (or failed) before `--after`; the screenshot shows it where it ended.
    #[error("the run ended at t = {t:.3} s before --after {after}: {reason}")]
    EndedEarly {
        /// Simulated time when it ended, seconds.
        t: f64,
        /// The `--after` asked for, seconds.
        after: f64,
        /// Why it ended.
        reason: String,
    },
}

/// Why the run has stopped for good, if it has.
fn end_reason(state: &RunState) -> Option<String> {
    match state {
        RunState::Ended(why) => Some(why.to_string()),
        RunState::Failed(why) => Some(format!("it failed: {why}")),
        RunState::Paused | RunState::Running => None,
    }
}

/// The embedded viewer's end of the recording stream.
struct ViewerSink(LogSender);

impl LogSink for ViewerSink {
    fn send(&self, msg: rerun::log::LogMsg) {
        // The viewer closing first is normal at shutdown; the file sink keeps the recording.
        let _closed = self.0.send(msg.into());
    }

    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        match self.0.flush_blocking(timeout.min(VIEWER_FLUSH)) {
            // The window closed first: nothing is left to show the data; the file has it.
            Ok(()) | Err(re_log_channel::FlushError::Closed) => Ok(()),
            // Everything is in the channel; a viewer that is not redrawn (minimised) takes it
            // when it is, and a finishing run does not wait for that.
            Err(re_log_channel::FlushError::Timeout) => Ok(()),
        }
    }

    fn default_batcher_config(&self) -> rerun::log::ChunkBatcherConfig {
        dmp_ibvs::telemetry::live_batcher()
    }
}

/// Our screenshot request, told apart from the viewer's own.
struct WorkbenchScreenshot;

/// Where the screenshot is in its making.
enum Shot {
    /// Waiting for the run to reach the time.
    Waiting { file: PathBuf, after: f64 },
    /// The time is reached; waiting for the viewer to take in everything sent to it.
    Ingesting {
        file: PathBuf,
        ingested: Arc<AtomicBool>,
    },
    /// Taken in; waiting for the viewer to draw it.
    Settling { file: PathBuf, since: Instant },
    /// Asked for; waiting for the image.
    Requested { file: PathBuf },
}

/// The viewer's time cursor on `sim_time`, from its `TimeUpdate` and `TimelineChange` events
/// (re_viewer reports them to its host through `StartupOptions::on_event`, on this thread).
#[derive(Default)]
struct Cursor {
    /// Seconds on the timeline shown.
    time: Cell<Option<f64>>,
    /// Whether the timeline shown is another than `sim_time`.
    elsewhere: Cell<bool>,
}

impl Cursor {
    fn on_event(&self, event: re_viewer::ViewerEvent) {
        match event.kind {
            re_viewer::ViewerEventKind::TimeUpdate { time } => {
                self.time.set(Some(time.as_secs_f64()));
            }
            re_viewer::ViewerEventKind::TimelineChange {
                timeline_name,
                time,
            } => {
                self.elsewhere
                    .set(timeline_name.as_str() != dmp_ibvs::telemetry::SIM_TIME);
                self.time.set(Some(time.as_secs_f64()));
            }
            _ => {}
        }
    }

    /// The cursor's simulated time, seconds, when the viewer shows `sim_time`.
    fn sim_time(&self) -> Option<f64> {
        self.time.get().filter(|_| !self.elsewhere.get())
    }
}

struct App {
    viewer: re_viewer::App,
    panel: Panel,
    workbench: Handle,
    shot: Option<Shot>,
    /// The viewer's end of the recording stream, to learn when it has taken in everything.
    viewer_sender: LogSender,
    /// Where the viewer's time cursor is, as its events tell (see [`Cursor`]).
    cursor: Rc<Cursor>,
    /// The rewound time the viewer's cursor was last moved to.
    shown_rewind: Option<f64>,
    outcome: Arc<std::sync::Mutex<Option<WindowError>>>,
}

/// Write an RGBA image as PNG.
fn write_png(file: &Path, image: &egui::ColorImage) -> Result<(), WindowError> {
    let [width, height] = image.size.map(|n| n as u32);
    let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
    image::save_buffer_with_format(
        file,
        &rgba,
        width,
        height,
        image::ExtendedColorType::Rgba8,
        image::ImageFormat::Png,
    )
    .map_err(|source| WindowError::Screenshot {
        file: file.to_path_buf(),
        source,
    })
}

impl App {
    /// The screenshot's next stage, given the status and this frame's input.
    /// Start waiting until the viewer has taken in what was sent to it: flushes of its channel
    /// (each returns once everything sent before it is received) until one finds nothing
    /// pending, or [`INGEST`] passes.
    fn ingesting(&self, file: PathBuf) -> Shot {
        let ingested = Arc::new(AtomicBool::new(false));
        let done = Arc::clone(&ingested);
        let sender = self.viewer_sender.clone();
        let waited = std::thread::Builder::new()
            .name("screenshot ingest".to_owned())
            .spawn(move || {
                let deadline = Instant::now() + INGEST;
                while Instant::now() < deadline {
                    let started = Instant::now();
                    let flushed = sender.flush_blocking(deadline - started);
                    if flushed.is_err() || started.elapsed() < Duration::from_millis(20) {
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(100));
                }
                done.store(true, Ordering::Release);
            });
        if waited.is_err() {
            // No thread to wait with: fall back to the fixed settling time.
            ingested.store(true, Ordering::Release);
        }
        Shot::Ingesting { file, ingested }
    }

    fn advance_shot(&mut self, ctx: &egui::Context, status: &Status) {
        let Some(shot) = self.shot.take() else {
            return;
        };
        self.shot = match shot {
            Shot::Waiting { file, after } if status.t + 1e-9 >= after => Some(self.ingesting(file)),
            Shot::Waiting { file, after } => match end_reason(&status.state) {
                // It will not reach `after`: the screenshot of what there is, then the error.
                Some(reason) => {
                    self.set_outcome(WindowError::EndedEarly {
                        t: status.t,
                        after,
                        reason,
                    });
                    Some(self.ingesting(file))
                }
                None => Some(Shot::Waiting { file, after }),
            },
            Shot::Ingesting { file, ingested } if ingested.load(Ordering::Acquire) => {
                Some(Shot::Settling {
                    file,
                    since: Instant::now(),
                })
            }
            Shot::Settling { file, since } if since.elapsed() >= SETTLE => {
                ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(egui::UserData::new(
                    WorkbenchScreenshot,
                )));
                Some(Shot::Requested { file })
            }
            Shot::Requested { file } => {
                let image = ctx.input(|i| {
                    i.raw.events.iter().find_map(|e| match e {
                        egui::Event::Screenshot {
                            user_data, image, ..
                        } if user_data
                            .data
                            .as_ref()
                            .is_some_and(|d| d.is::<WorkbenchScreenshot>()) =>
                        {
                            Some(Arc::clone(image))
                        }
                        _ => None,
                    })
                });
                match image {
                    Some(image) => {
                        if let Err(e) = write_png(&file, &image) {
                            self.set_outcome(e);
                        }
                        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                        None
                    }
                    None => Some(Shot::Requested { file }),
                }
            }
            settling => Some(settling),
        };
    }

    fn set_outcome(&self, error: WindowError) {
        let mut outcome = self
            .outcome
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        outcome.get_or_insert(error);
    }
}

impl App {
    /// After a rewind, pause the viewer's time and put its cursor on the rewound frame, so that
    /// what it shows is that frame (a rewind to the cursor is there already; a typed time is
    /// not).
    fn show_rewind(&mut self, status: &Status) {
        if status.rewound == self.shown_rewind {
            return;
        }
        self.shown_rewind = status.rewound;
        let (Some(t), Some(store_id)) = (status.rewound, self.viewer.active_recording_id()) else {
            return;
        };
        use re_viewer::external::re_viewer_context::{
            SystemCommand, SystemCommandSender as _, TimeControlCommand,
        };
        self.viewer
            .command_sender
            .send_system(SystemCommand::TimeControlCommands {
                store_id: store_id.clone(),
                time_commands: vec![
                    TimeControlCommand::Pause,
                    TimeControlCommand::SetTime(
                        re_viewer::external::re_log_types::TimeReal::from_secs(t),
                    ),
                ],
            });
    }
}

impl eframe::App for App {
    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        self.viewer.save(storage);
    }

    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let status = self.workbench.status();
        let workbench = self.workbench.clone();
        egui::Panel::left("dmp-ibvs panel")
            .default_size(330.0)
            .show(ui, |ui| {
                self.panel.set_cursor(self.cursor.sim_time());
                egui::ScrollArea::vertical().show(ui, |ui| {
                    self.panel.ui(ui, &status, &mut |command| {
                        // The thread ends only when the window does; its status says why.
                        let _ended = workbench.send(command);
                    });
                });
            });
        self.show_rewind(&status);
        self.viewer.ui(ui, frame);
        self.advance_shot(ui.ctx(), &status);
        ui.ctx().request_repaint_after(Duration::from_millis(50));
    }

    fn logic(&mut self, ctx: &egui::Context, frame: &mut eframe::Frame) {
        self.viewer.logic(ctx, frame);
    }
}

/// Start the thread that ends the window on Ctrl-C even when it is not redrawn (minimised):
/// it asks the window to close and to redraw, and when the window is still there after
/// [`CLOSE_GRACE`], finishes the run itself and ends the process with status 130.
fn watch_ctrl_c(
    ctx: egui::Context,
    workbench: Handle,
    stop: Arc<AtomicBool>,
    closed: Arc<AtomicBool>,
) -> std::io::Result<()> {
    let close = move || {
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        ctx.request_repaint();
    };
    std::thread::Builder::new()
        .name("ctrl-c".to_owned())
        .spawn(move || {
            let outcome = watch_stop(
                &stop,
                &closed,
                &workbench,
                &close,
                CLOSE_GRACE,
                FINISH_TIMEOUT,
            );
            if let Interrupt::Forced { finished } = outcome {
                let recording = if finished {
                    "the run and its recording are finished"
                } else {
                    "the simulation thread did not finish the recording in time"
                };
                eprintln!(
                    "interrupted: the window did not close within {} s; {recording}",
                    CLOSE_GRACE.as_secs_f64()
                );
                std::process::exit(INTERRUPTED);
            }
        })
        .map(drop)
}

/// Open the window on a scene and run until it is closed (or Ctrl-C raises `stop`, or the
/// screenshot is written). The recording is finished either way.
pub fn run(options: WindowOptions, stop: Arc<AtomicBool>) -> Result<(), WindowError> {
    if !has_display() {
        return Err(WindowError::NoDisplay);
    }
    let (sender, receiver) = re_log_channel::log_channel(LogSource::Sdk);
    let viewer_sender = sender.clone();
    let mut sinks: Vec<Arc<dyn LogSink>> = vec![Arc::new(ViewerSink(sender))];
    if let Some(file) = &options.save {
        sinks.push(Arc::new(coalesced_file_sink(file)?));
    }
    // Served until the window's run is finished (dropped at the end of this function).
    let _web = match &options.web {
        Some(serve) => {
            let (sink, web) = serve.open()?;
            sinks.push(Arc::from(sink));
            println!("serving the web viewer: open {}", web.url());
            Some(web)
        }
        None => None,
    };
    let screenshot = options.screenshot.clone();
    let workbench = Workbench::start(
        &options.scene,
        Options {
            sinks,
            run: screenshot.is_none(),
            speed: if screenshot.is_some() {
                Speed::Fastest
            } else {
                Speed::RealTime
            },
        },
    )?;
    if let Some((_, after)) = &screenshot {
        workbench.send(Command::RunUntil(*after))?;
    }
    let runtime = tokio::runtime::Runtime::new().map_err(|e| WindowError::Runtime(Box::new(e)))?;
    let _entered = runtime.enter();
    let async_runtime = re_viewer::AsyncRuntimeHandle::from_current_tokio_runtime_or_wasmbindgen()
        .map_err(|e| WindowError::Runtime(Box::new(e)))?;
    let main_thread = re_viewer::MainThreadToken::i_promise_i_am_on_the_main_thread();
    let mut native = re_viewer::native::eframe_options(None);
    native.viewport = native
        .viewport
        .with_app_id("dmp-ibvs")
        .with_inner_size([1600.0, 1000.0]);
    let outcome = Arc::new(std::sync::Mutex::new(None));
    let app_outcome = Arc::clone(&outcome);
    let shot = screenshot.map(|(file, after)| Shot::Waiting { file, after });
    let handle = workbench.handle();
    let interrupted = Arc::clone(&stop);
    let closed = Arc::new(AtomicBool::new(false));
    let window_closed = Arc::clone(&closed);
    let cursor = Rc::new(Cursor::default());
    let events = Rc::clone(&cursor);
    let startup = re_viewer::StartupOptions {
        persist_state: false,
        hide_welcome_screen: true,
        on_event: Some(Rc::new(move |event| events.on_event(event))),
        ..Default::default()
    };
    let shown = eframe::run_native(
        "dmp-ibvs workbench",
        native,
        Box::new(move |cc| {
            re_viewer::customize_eframe_and_setup_renderer(cc)?;
            watch_ctrl_c(cc.egui_ctx.clone(), handle.clone(), stop, window_closed)?;
            let mut viewer = re_viewer::App::new(
                main_thread,
                re_viewer::build_info(),
                re_viewer::AppEnvironment::Custom("dmp-ibvs workbench".to_owned()),
                startup,
                cc,
                None,
                async_runtime,
            );
            viewer.add_log_receiver(receiver);
            Ok(Box::new(App {
                viewer,
                panel: Panel::default(),
                workbench: handle,
                shot,
                viewer_sender,
                cursor,
                shown_rewind: None,
                outcome: app_outcome,
            }))
        }),
    )
    .map_err(|e| WindowError::Window(Box::new(e)));
    closed.store(true, Ordering::Release);
    // Whatever closed the window, the run's summary and recording are finished here.
    let finished = workbench.shutdown();
    shown?;
    let failed = outcome
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .take();
    if let Some(error) = failed {
        return Err(error);
    }
    let status = finished?;
    if let RunState::Failed(why) = status.state {
        return Err(WindowError::Run(why));
    }
    if interrupted.load(Ordering::Relaxed) {
        return Err(WindowError::Interrupted { t: status.t });
    }
    Ok(())
}

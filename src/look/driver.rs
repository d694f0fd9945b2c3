//! The look loop: one thread owns the [`Session`]; file changes and the page's requests reach
//! it as [`Request`]s on a channel, between passes. After each pass it publishes a [`Status`]
//! and the image as PNG bytes in [`Shared`] (which the web server reads), writes the PNG
//! preview if asked, and tells the caller what happened through [`Event`]s (which the command
//! line prints). Every file it writes goes through the caller's output check and is written
//! atomically. An image the PNG encoder refuses is published as the reason (the page gets a
//! 500 with it) and told as [`Event::Failed`].

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use serde::Serialize;

use super::params::{self, MaterialInfo};
use super::watch::Change;
use super::{Pass, Problem, Reload, Session, View};
use crate::render::scene::IntegratorKind;
use crate::render::film::{Aov, Film, Window, exr, png};

/// What the loop is asked to do. A page's request is acted on only if the loop takes its
/// [`Claim`].
pub enum Request {
    Files(Change),
    SetParam { material: String, param: String, value: Vec<f32>, claim: Claim, reply: Sender<Result<(), String>> },
    /// Writes the current image to the EXR output; the reply names it.
    SaveExr { claim: Claim, reply: Sender<Result<PathBuf, String>> },
    /// Moves the camera (`None`: back to the scene file's).
    SetView { view: Option<View>, claim: Claim, reply: Sender<Result<(), String>> },
    /// Renders with another integrator from now on.
    SetIntegrator { kind: IntegratorKind, claim: Claim, reply: Sender<Result<(), String>> },
    /// The preview's exposure in stops.
    SetExposure { stops: f32, claim: Claim, reply: Sender<Result<(), String>> },
    /// Shows an AOV instead of the image (`None`: the image).
    ShowAov { aov: Option<Aov>, claim: Claim, reply: Sender<Result<(), String>> },
}

impl Request {
    /// Answers a page's request with `why` and does nothing (if the asker still waits).
    pub fn refuse(self, why: &str) {
        if !self.claim().is_some_and(Claim::take) {
            return;
        }
        let why = why.to_string();
        match self {
            Request::Files(_) => {}
            Request::SetParam { reply, .. } | Request::SetView { reply, .. } | Request::SetIntegrator { reply, .. } | Request::SetExposure { reply, .. } | Request::ShowAov { reply, .. } => {
                let _ = reply.send(Err(why));
            }
            Request::SaveExr { reply, .. } => {
                let _ = reply.send(Err(why));
            }
        }
    }

    /// The claim of a page's request (`None` for file changes).
    fn claim(&self) -> Option<&Claim> {
        match self {
            Request::Files(_) => None,
            Request::SetParam { claim, .. } | Request::SaveExr { claim, .. } | Request::SetView { claim, .. } | Request::SetIntegrator { claim, .. } | Request::SetExposure { claim, .. } | Request::ShowAov { claim, .. } => Some(claim),
        }
    }
}

/// The loop's requests as their senders (the file watcher, the page's server) hold them:
/// sending one also interrupts the pass under way, so the loop takes it within a tile rather
/// than after the pass. Saving the EXR does not interrupt: it wants the image as it is.
#[derive(Clone)]
pub struct Requests {
    send: Sender<Request>,
    interrupt: Arc<AtomicBool>,
}

impl Requests {
    /// The sending side of `send`'s channel, and the flag the loop's passes watch.
    pub fn new(send: Sender<Request>) -> (Requests, Arc<AtomicBool>) {
        let interrupt = Arc::new(AtomicBool::new(false));
        (Requests { send, interrupt: interrupt.clone() }, interrupt)
    }

    /// Sends `request` (`Err` gives it back when the loop is gone), then interrupts the pass
    /// (after, so that the loop, which clears the flag before it takes requests, finds it).
    pub fn send(&self, request: Request) -> Result<(), std::sync::mpsc::SendError<Request>> {
        let interrupts = !matches!(request, Request::SaveExr { .. });
        self.send.send(request)?;
        if interrupts {
            self.interrupt.store(true, Ordering::SeqCst);
        }
        Ok(())
    }
}

/// Decides a page's request once: the loop takes it to act on it, the asker takes it to
/// withdraw it when it stops waiting for the answer, and the first wins. So a request whose
/// answer timed out changes nothing later.
#[derive(Clone, Debug, Default)]
pub struct Claim(Arc<AtomicBool>);

impl Claim {
    /// True for the first caller only.
    pub fn take(&self) -> bool {
        !self.0.swap(true, Ordering::SeqCst)
    }
}

/// What the loop did, for the terminal.
pub enum Event {
    /// A change and its reload, told after the first pass that followed it (`first_pass`:
    /// from the change's arrival to that pass's end), or at once if nothing was swapped in.
    /// `inputs`: the scene's input files after it (new folders to watch).
    Reloaded { reload: Reload, first_pass: Option<Duration>, problems: Vec<Problem>, inputs: Vec<PathBuf> },
    Param { material: String, param: String, first_pass: Duration },
    /// The camera moved from the page.
    View { first_pass: Duration },
    Pass(Pass),
    /// A pass that could not render, or a file that could not be written.
    Failed(String),
    Saved(PathBuf),
}

/// What the page shows.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Status {
    /// Increases with every image published.
    pub version: u64,
    pub width: u32,
    pub height: u32,
    pub pass: u32,
    pub spp: u32,
    pub target_spp: u32,
    pub integrator: String,
    /// The last pass, and every pass since the last restart.
    pub pass_ms: f64,
    pub render_ms: f64,
    /// The last reload's compile time and its time from the change to the first pass.
    pub compile_ms: f64,
    pub first_pass_ms: f64,
    /// Shaders compiled since the start (a parameter edit adds none).
    pub compiles: u64,
    pub reloads: u64,
    pub last_change: String,
    pub problems: Vec<Problem>,
    pub materials: Vec<MaterialInfo>,
    pub camera: CameraInfo,
    /// The preview's exposure in stops.
    pub exposure: f32,
    /// What the image shows: `image`, or an AOV's name.
    pub shown: String,
    /// Passes a change interrupted, and drafts shown after a change, since the start.
    pub interrupted: u64,
    pub drafts: u64,
}

/// The camera as the page moves it: where it is, its frame, and the distance to the point it
/// orbits (the plane in focus).
#[derive(Clone, Debug, Default, Serialize)]
pub struct CameraInfo {
    pub position: [f32; 3],
    pub forward: [f32; 3],
    pub up: [f32; 3],
    pub right: [f32; 3],
    pub focus_distance: f32,
    /// Set from the page rather than the scene file.
    pub from_page: bool,
}

/// A shader file as the page's source view shows it: named as the scene names it (as its
/// problems are), with its text as it is on disk now (the broken text, when it is broken).
#[derive(Clone, Debug, Default, Serialize)]
pub struct SourceFile {
    pub file: String,
    pub text: String,
}

/// The image as the page gets it: its PNG bytes (empty before the first pass), or why it
/// could not be encoded.
pub type Image = Result<Arc<Vec<u8>>, String>;

/// The status and the image, with a condition variable signalled on each update, and the
/// shaders' sources.
pub struct Shared {
    state: Mutex<(Status, Image)>,
    updated: Condvar,
    sources: Mutex<Arc<Vec<SourceFile>>>,
}

impl Default for Shared {
    fn default() -> Shared {
        Shared { state: Mutex::new((Status::default(), Ok(Arc::default()))), updated: Condvar::new(), sources: Mutex::default() }
    }
}

impl Shared {
    pub fn status(&self) -> Status {
        self.state.lock().unwrap_or_else(|e| e.into_inner()).0.clone()
    }

    /// The last image's PNG bytes, or why the last image could not be encoded (a page must
    /// not be served an empty image as if it were one).
    pub fn png(&self) -> Image {
        self.state.lock().unwrap_or_else(|e| e.into_inner()).1.clone()
    }

    /// The scene's shader files, read when the scene or a shader last reloaded.
    pub fn sources(&self) -> Arc<Vec<SourceFile>> {
        self.sources.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// Waits up to `timeout` for a status newer than `version`; returns the current one.
    pub fn wait_newer(&self, version: u64, timeout: Duration) -> Status {
        let guard = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let (guard, _) = self.updated.wait_timeout_while(guard, timeout, |s| s.0.version <= version).unwrap_or_else(|e| e.into_inner());
        guard.0.clone()
    }

    /// Shows `problems` alone: the scene has not loaded, so there is no image or material.
    pub fn show_unloaded(&self, problems: Vec<Problem>) {
        self.publish(|s, _| s.problems = problems);
    }

    fn publish(&self, update: impl FnOnce(&mut Status, &mut Image)) {
        let mut guard = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let (status, png) = &mut *guard;
        update(status, png);
        status.version += 1;
        self.updated.notify_all();
    }
}

/// Where the loop writes, and the check each write passes first (no output onto an input of
/// the scene as it is now).
pub struct Outputs<'a> {
    pub exr: PathBuf,
    /// The PNG written after every pass (`--no-web`), if any.
    pub png_each_pass: Option<PathBuf>,
    /// Writes the EXR when the image reaches its samples, and on stopping if a pass finished
    /// since (`--no-web`, which has no page to ask for it).
    pub exr_when_complete: bool,
    pub check: &'a dyn Fn(&[PathBuf]) -> Result<(), String>,
}

/// How long the loop sleeps on its channel when the image is complete.
const IDLE_WAIT: Duration = Duration::from_millis(100);

/// Runs until `stop` is set (or every sender is gone and the image is complete).
pub fn run(session: &mut Session, requests: &Receiver<Request>, shared: &Shared, outputs: &Outputs, stop: &AtomicBool, on_event: &mut dyn FnMut(Event)) {
    publish_state(session, shared, None);
    // The change whose first pass is still to come, with when it arrived.
    let mut pending: Option<(Instant, PendingKind)> = None;
    // A pass finished since the EXR was last written (`exr_when_complete`).
    let mut unsaved = false;
    while !stop.load(Ordering::SeqCst) {
        // Cleared before the requests are taken: one sent from now on interrupts the next pass.
        session.interrupt.store(false, Ordering::SeqCst);
        let first = if session.progression.next_pass().is_none() {
            match requests.recv_timeout(IDLE_WAIT) {
                Ok(r) => Some(r),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => break,
            }
        } else {
            requests.try_recv().ok()
        };
        let mut changes: Vec<Change> = Vec::new();
        for request in first.into_iter().chain(std::iter::from_fn(|| requests.try_recv().ok())) {
            match request {
                Request::Files(c) => changes.push(c),
                // Withdrawn: the asker was told that nothing was done.
                r if r.claim().is_some_and(|c| !c.take()) => {}
                Request::SetParam { material, param, value, reply, .. } => {
                    let result = session.set_param(&material, &param, &value);
                    if result.is_ok() {
                        pending = Some((Instant::now(), PendingKind::Param { material, param }));
                        publish_state(session, shared, None);
                    }
                    let _ = reply.send(result);
                }
                Request::SaveExr { reply, .. } => {
                    let result = save_exr(session, outputs);
                    if let Ok(p) = &result {
                        on_event(Event::Saved(p.clone()));
                    }
                    let _ = reply.send(result);
                }
                Request::SetView { view, reply, .. } => {
                    let result = session.set_view(view);
                    if result.is_ok() {
                        pending = Some((Instant::now(), PendingKind::View));
                        publish_state(session, shared, None);
                    }
                    let _ = reply.send(result);
                }
                Request::SetExposure { stops, reply, .. } => {
                    let result = session.set_exposure(stops);
                    if result.is_ok() {
                        publish_preview(session, shared);
                    }
                    let _ = reply.send(result);
                }
                Request::ShowAov { aov, reply, .. } => {
                    session.show_aov(aov);
                    pending = Some((Instant::now(), PendingKind::View));
                    publish_state(session, shared, None);
                    let _ = reply.send(Ok(()));
                }
                Request::SetIntegrator { kind, reply, .. } => match session.set_integrator(kind) {
                    Ok(reload) => {
                        publish_state(session, shared, Some(&reload));
                        pending = Some((Instant::now(), PendingKind::Reload(reload)));
                        let _ = reply.send(Ok(()));
                    }
                    Err(e) => {
                        let _ = reply.send(Err(e));
                    }
                },
            }
        }
        if !changes.is_empty() {
            let arrived = Instant::now();
            let all = changes.iter().any(|c| c.0.is_none());
            let paths: Vec<PathBuf> = changes.into_iter().flat_map(|c| c.0.unwrap_or_default()).collect();
            let reload = session.reload(if all { None } else { Some(&paths) });
            if !reload.what.is_empty() {
                publish_state(session, shared, Some(&reload));
                if reload.restarted {
                    pending = Some((arrived, PendingKind::Reload(reload)));
                } else {
                    on_event(Event::Reloaded { reload, first_pass: None, problems: session.problems(), inputs: session.inputs().to_vec() });
                }
            }
        }
        let Some(result) = session.render_pass() else { continue };
        match result {
            Ok(pass) => {
                if let Err(e) = publish_pass(session, shared, &pass, pending.as_ref().map(|p| p.0)) {
                    on_event(Event::Failed(e));
                }
                if let Some(path) = &outputs.png_each_pass {
                    if let Err(e) = write_png(session, path, outputs) {
                        on_event(Event::Failed(e));
                    }
                }
                unsaved = true;
                // The image reached its samples: what a look-dev user keeps, written without a page.
                if outputs.exr_when_complete && session.progression.next_pass().is_none() {
                    save_and_tell(session, outputs, &mut unsaved, on_event);
                }
                on_event(Event::Pass(pass));
                if let Some((arrived, kind)) = pending.take() {
                    let first_pass = arrived.elapsed();
                    on_event(match kind {
                        PendingKind::Reload(reload) => Event::Reloaded { reload, first_pass: Some(first_pass), problems: session.problems(), inputs: session.inputs().to_vec() },
                        PendingKind::Param { material, param } => Event::Param { material, param, first_pass },
                        PendingKind::View => Event::View { first_pass },
                    });
                }
            }
            Err(problem) => {
                shared.publish(|s, _| s.problems = session.problems().into_iter().chain([problem.clone()]).collect());
                on_event(Event::Failed(problem.text));
            }
        }
    }
    // Stopped with an image newer than the EXR: it is kept too.
    if outputs.exr_when_complete && unsaved {
        save_and_tell(session, outputs, &mut unsaved, on_event);
    }
}

/// Writes the EXR output (`exr_when_complete`) and tells the caller how it went.
fn save_and_tell(session: &Session, outputs: &Outputs, unsaved: &mut bool, on_event: &mut dyn FnMut(Event)) {
    match save_exr(session, outputs) {
        Ok(p) => {
            *unsaved = false;
            on_event(Event::Saved(p));
        }
        Err(e) => on_event(Event::Failed(e)),
    }
}

enum PendingKind {
    Reload(Reload),
    Param { material: String, param: String },
    View,
}

/// Publishes what a reload or parameter edit changed (problems, parameters, counters) without
/// a new image.
fn publish_state(session: &Session, shared: &Shared, reload: Option<&Reload>) {
    // Before the status, so that a page told of a reload finds the sources it shows.
    *shared.sources.lock().unwrap_or_else(|e| e.into_inner()) = Arc::new(sources_of(session));
    shared.publish(|s, _| {
        s.problems = session.problems();
        s.materials = params::materials(&session.scene.materials);
        s.compiles = session.compiles;
        s.integrator = session.scene.render.integrator.name().to_string();
        // The progression as it is: after a restart, no pass yet (the image is the last one's
        // until the next pass is published).
        (s.pass, s.spp) = (session.progression.shown_passes(), session.progression.spp);
        s.shown = session.shown_aov.map_or("image", Aov::name).to_string();
        let c = &session.scene.camera;
        s.camera = CameraInfo { position: c.position.to_array(), forward: c.forward.to_array(), up: c.up.to_array(), right: c.right.to_array(), focus_distance: c.focus_distance, from_page: session.view_is_set() };
        s.target_spp = session.progression.target;
        (s.interrupted, s.drafts) = (session.interrupted, session.drafts);
        if let Some(r) = reload {
            s.reloads += 1;
            s.compile_ms = r.compile_time.as_secs_f64() * 1e3;
            s.last_change = r.what.join(", ");
        }
    });
}

/// Each shader file the scene's materials use, once, in material order. A file that cannot be
/// read now shows why instead of its text.
fn sources_of(session: &Session) -> Vec<SourceFile> {
    let mut seen = std::collections::BTreeSet::new();
    let mut files = Vec::new();
    for m in &session.scene.materials {
        let file = m.shader.shader().file.clone();
        if !seen.insert(file.clone()) {
            continue;
        }
        let text = match crate::compile::read_shader_file(std::path::Path::new(&file)) {
            Ok(bytes) => String::from_utf8_lossy(&bytes).into_owned(),
            Err(e) => format!("({e})"),
        };
        files.push(SourceFile { file, text });
    }
    files
}

/// Publishes a finished pass with its image; `Err` says why the image could not be encoded
/// as PNG (the page is then answered with that, not an empty image).
fn publish_pass(session: &Session, shared: &Shared, pass: &Pass, change: Option<Instant>) -> Result<(), String> {
    let p = &session.progression;
    let image = preview_png(session);
    let result = image.as_ref().map(|_| ()).map_err(Clone::clone);
    shared.publish(|s, png| {
        *png = image;
        s.exposure = session.exposure;
        (s.width, s.height, s.pass, s.spp, s.target_spp) = (p.width, p.height, pass.pass, pass.total_spp, p.target);
        s.pass_ms = pass.took.as_secs_f64() * 1e3;
        s.render_ms = if pass.pass == 1 { s.pass_ms } else { s.render_ms + s.pass_ms };
        if let Some(t) = change {
            s.first_pass_ms = t.elapsed().as_secs_f64() * 1e3;
        }
        s.problems = session.problems();
        (s.interrupted, s.drafts) = (session.interrupted, session.drafts);
    });
    result
}

/// The preview (the image under the exposure) as the page gets it.
fn preview_png(session: &Session) -> Image {
    let p = &session.progression;
    encoded(png::encode_rgb(p.width, p.height, &session.preview()))
}

/// The page's image from the encoder's result.
fn encoded(bytes: std::io::Result<Vec<u8>>) -> Image {
    bytes.map(Arc::new).map_err(|e| format!("cannot encode the image as PNG: {e}"))
}

/// Publishes the image again under a new exposure: nothing rendered, the pass unchanged.
fn publish_preview(session: &Session, shared: &Shared) {
    let p = &session.progression;
    if p.shown_passes() == 0 {
        shared.publish(|s, _| s.exposure = session.exposure);
        return;
    }
    let image = preview_png(session);
    shared.publish(|s, png| {
        *png = image;
        s.exposure = session.exposure;
    });
}

fn film_of(session: &Session) -> Film {
    let p = &session.progression;
    let mut film = Film::new(p.width, p.height, Window::full(p.width, p.height), &[]);
    film.rgb = p.image();
    film
}

fn save_exr(session: &Session, outputs: &Outputs) -> Result<PathBuf, String> {
    if session.progression.spp == 0 {
        return Err("no pass has finished yet".into());
    }
    (outputs.check)(session.inputs())?;
    exr::write(&outputs.exr, &film_of(session)).map_err(|e| e.to_string())?;
    Ok(outputs.exr.clone())
}

fn write_png(session: &Session, path: &std::path::Path, outputs: &Outputs) -> Result<(), String> {
    (outputs.check)(session.inputs())?;
    let p = &session.progression;
    png::write_rgb(path, p.width, p.height, &session.preview()).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An image the encoder refuses is published as the encoder's reason, which the page is
    /// answered with, never as empty PNG bytes that look like an image.
    #[test]
    fn an_image_that_cannot_be_encoded_is_published_as_an_error() {
        let shared = Shared::default();
        assert_eq!(shared.png().map(|b| b.len()), Ok(0), "before the first pass: no image yet");
        // Two by two pixels from one: the encoder refuses the short data.
        let refused = encoded(png::encode_rgb(2, 2, &[glam::Vec3::ONE]));
        shared.publish(|_, png| *png = refused);
        let why = shared.png().expect_err("an encoding failure is not an image");
        assert!(why.contains("cannot encode the image as PNG"), "{why}");
        let fine = encoded(png::encode_rgb(2, 2, &[glam::Vec3::ONE; 4]));
        shared.publish(|_, png| *png = fine);
        assert!(shared.png().is_ok_and(|b| b.starts_with(b"\x89PNG")));
    }
}

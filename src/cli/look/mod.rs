//! `shadecut look SCENE.toml`: look development. Opens the scene, renders it progressively,
//! reloads what changes on disk (see [`shadecut::look`]) and serves a page with the image,
//! the shader errors and a control per parameter ([`server`]); `--no-web` writes the PNG
//! preview after every pass instead (a line each), and the EXR when the image reaches its
//! samples and at Ctrl-C. One terminal line per reload. Ctrl-C ends it between
//! passes; every file is written atomically, so none is left partial.

mod guard;
mod http;
mod server;

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::Duration;

use clap::Args;

use super::outputs::{Output, refuse_missing_folders, refuse_overwrites};
use shadecut::look::driver::{self, Event, Outputs, Request, Shared};
use shadecut::look::watch::{self, Watcher};
use shadecut::look::{Problem, Session};
use shadecut::render::scene::{IntegratorKind, Overrides};

#[derive(Args)]
pub struct LookArgs {
    /// The scene file (TOML; see docs/SCENES.md).
    pub scene: PathBuf,
    /// The page's port (0: any free one; the URL is printed).
    #[arg(long, default_value_t = 8765)]
    pub port: u16,
    /// The address to serve on. Only loopback addresses unless --allow-remote.
    #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    pub bind: IpAddr,
    /// Serve beyond this machine (the page can change what is rendered and saved).
    #[arg(long)]
    pub allow_remote: bool,
    /// Overrides the scene's integrator.
    #[arg(long, value_parser = super::render::parse_integrator)]
    pub integrator: Option<IntegratorKind>,
    /// Opens the page in the desktop's browser (xdg-open).
    #[arg(long)]
    pub open: bool,
    /// No page: write the PNG preview after every pass (one line each), and the EXR (-o)
    /// when the image reaches its samples and at Ctrl-C.
    #[arg(long)]
    pub no_web: bool,
    /// The EXR that "save" writes, or --no-web when the image is complete (default: the
    /// scene's name with .exr, in the current directory); the PNG preview of --no-web goes
    /// beside it.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Samples per pixel to stop at (default: the scene's render.spp).
    #[arg(long)]
    pub spp: Option<u32>,
    /// Render threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Set by SIGINT or SIGTERM; the loop ends at its next check.
static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

pub fn run(args: LookArgs) -> ExitCode {
    match look(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("{message}");
            ExitCode::FAILURE
        }
    }
}

fn outputs_of(exr: &Path, no_web: bool) -> Vec<Output> {
    let mut list = vec![Output::new("-o", exr)];
    if no_web {
        list.push(Output::new("the PNG preview", exr.with_extension("png")));
    }
    list
}

fn look(args: &LookArgs) -> Result<(), String> {
    super::start_threads(args.threads)?;
    let exr = args.output.clone().unwrap_or_else(|| PathBuf::from(args.scene.file_stem().map_or("look".into(), |s| s.to_os_string())).with_extension("exr"));
    if !exr.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) {
        return Err(format!("-o {}: the output is an OpenEXR image and its name must end in .exr", exr.display()));
    }
    let outputs = outputs_of(&exr, args.no_web);
    refuse_missing_folders(&outputs)?;
    refuse_overwrites(&outputs, std::slice::from_ref(&args.scene))?;
    // A flag no edit of the scene fixes is refused at once (a scene error is waited on).
    if let Some(why) = args.spp.and_then(|spp| shadecut::render::sampling::too_many_samples(&format!("--spp {spp}"), spp)) {
        return Err(format!("{}: error: {why}", args.scene.display()));
    }
    // A long BVH build (a large scene, at start or on a reload) prints its progress as render's does.
    let overrides = Overrides { spp: args.spp, integrator: args.integrator, build_progress: super::render::bvh_progress(), ..Overrides::default() };
    let check = |inputs: &[PathBuf]| refuse_overwrites(&outputs, inputs);

    let (send, requests) = mpsc::channel();
    let (send, interrupt) = driver::Requests::new(send);
    let watch_send = send.clone();
    let ours: Vec<PathBuf> = outputs.iter().map(|o| o.path.clone()).collect();
    let mut watcher = Watcher::new(move |change| match change {
        Ok(c) => {
            let _ = watch_send.send(Request::Files(watch::without(c, &ours)));
        }
        Err(e) => eprintln!("warning: {e}"),
    })?;
    watcher.watch(std::slice::from_ref(&args.scene))?;
    let first = Session::open(&args.scene, overrides.clone());
    if let Err(message) = &first {
        if !args.scene.is_file() {
            return Err(message.clone());
        }
    }

    let shared = Arc::new(Shared::default());
    let web = if args.no_web { None } else { Some(server::bind(SocketAddr::new(args.bind, args.port), args.allow_remote, server::Limits::from_env()?)?) };
    let serving = web.as_ref().map(|w| w.start(shared.clone(), send.clone())).transpose()?;
    drop(send);
    let stop_web = || {
        if let (Some(w), Some(t)) = (&web, serving) {
            w.stop();
            let _ = t.join();
        }
    };
    if let Some(w) = &web {
        let url = format!("http://{}/", w.addr);
        println!("look: serving {url} (Ctrl-C to stop)");
        if args.open {
            if let Err(e) = std::process::Command::new("xdg-open").arg(&url).spawn() {
                eprintln!("warning: --open: cannot start xdg-open: {e}");
            }
        }
    } else {
        if args.open {
            eprintln!("warning: --open does nothing with --no-web: there is no page to open");
        }
        println!("look: writing {} after every pass, and {} when the image reaches its samples and at Ctrl-C (Ctrl-C to stop)", exr.with_extension("png").display(), exr.display());
    }
    flush();
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
    let Some(mut session) = open_when_it_loads(&args.scene, &overrides, first, &requests, &shared) else {
        stop_web();
        println!("look: stopped");
        return Ok(());
    };
    check(session.inputs())?;
    watcher.watch(session.inputs())?;
    let driver_outputs = Outputs { exr: exr.clone(), png_each_pass: args.no_web.then(|| exr.with_extension("png")), exr_when_complete: args.no_web, check: &check };
    let mut on_event = |event: Event| print_event(&event, &mut watcher, args.no_web);
    session.interrupt = interrupt;
    driver::run(&mut session, &requests, &shared, &driver_outputs, &STOP, &mut on_event);
    stop_web();
    println!("look: stopped");
    Ok(())
}

/// How often a scene that does not load is tried again when nothing in its folder changed
/// (what it names may be elsewhere, e.g. a shader in another folder).
const RETRY: Duration = Duration::from_secs(1);

/// The scene opened (`first`: the attempt made before the page was served, so that a scene
/// that loads is open when the page is). While it does not load (a scene, shader or mesh
/// error), shows why on the terminal and the page and tries again at each change in the
/// scene's folder and every [`RETRY`], until it loads (`Some`) or the user stops (`None`). A
/// path that is not a file at start was refused before (no edit fixes it); once waiting, a
/// file missing for a moment, as an editor's save by rename leaves it, is waited through.
fn open_when_it_loads(scene: &Path, overrides: &Overrides, first: Result<Session, String>, requests: &mpsc::Receiver<Request>, shared: &Shared) -> Option<Session> {
    let mut shown: Option<String> = None;
    let mut attempt = Some(first);
    loop {
        match attempt.take().unwrap_or_else(|| Session::open(scene, overrides.clone())) {
            Ok(session) => {
                if shown.is_some() {
                    println!("look: {} loaded", scene.display());
                    flush();
                }
                return Some(session);
            }
            Err(message) => {
                if shown.as_ref() != Some(&message) {
                    eprintln!("{message}");
                    println!("look: {} does not load; waiting for a fix (Ctrl-C to stop)", scene.display());
                    flush();
                    shared.show_unloaded(vec![Problem::whole(&scene.display().to_string(), message.clone())]);
                    shown = Some(message);
                }
            }
        }
        let retry_at = std::time::Instant::now() + RETRY;
        loop {
            if STOP.load(Ordering::SeqCst) {
                return None;
            }
            match requests.recv_timeout(Duration::from_millis(100)) {
                Ok(Request::Files(_)) => break,
                Ok(page) => page.refuse("the scene has not loaded yet (see its error)"),
                Err(mpsc::RecvTimeoutError::Timeout) if std::time::Instant::now() < retry_at => {}
                Err(mpsc::RecvTimeoutError::Timeout) => break,
                // No page and no watcher: only the timer is left.
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    std::thread::sleep(retry_at.saturating_duration_since(std::time::Instant::now()));
                    break;
                }
            }
        }
    }
}

fn flush() {
    use std::io::Write;
    let _ = std::io::stdout().flush();
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn print_problems(problems: &[Problem]) {
    for p in problems {
        eprint!("{}", p.text);
        if !p.text.ends_with('\n') {
            eprintln!();
        }
    }
}

/// One line per reload (and the problems it left); passes only with `--no-web` (the page shows
/// them otherwise): `pass N: S of T spp (X ms)`. After a reload the watcher learns of the
/// scene's new input folders.
fn print_event(event: &Event, watcher: &mut Watcher, passes: bool) {
    match event {
        Event::Reloaded { reload, first_pass, problems, inputs } => {
            if let Err(e) = watcher.watch(inputs) {
                eprintln!("warning: {e}");
            }
            let first = first_pass.map_or("no new image".to_string(), |t| format!("first pass {:.1} ms", ms(t)));
            let state = if problems.is_empty() { String::new() } else { format!("; {} problem{}, previous version kept", problems.len(), if problems.len() == 1 { "" } else { "s" }) };
            println!("reload: {} (compiled {}, {:.1} ms; {first}){state}", reload.what.join(", "), reload.compiled, ms(reload.compile_time));
            print_problems(problems);
        }
        Event::Param { material, param, first_pass } => println!("param: {material}.{param} (compiled 0; first pass {:.1} ms)", ms(*first_pass)),
        Event::Pass(p) if passes => println!("pass {}: {} of {} spp ({:.1} ms)", p.pass, p.total_spp, p.target_spp, ms(p.took)),
        // A drag moves the camera many times a second: not one line each.
        Event::Pass(_) | Event::View { .. } => {}
        Event::Failed(message) => eprintln!("error: {message}"),
        Event::Saved(path) => println!("wrote {}", path.display()),
    }
    flush();
}

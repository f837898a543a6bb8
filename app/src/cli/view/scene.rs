//! The viewer's background worker: loads meshes and rebuilds the renderer when a setting
//! that shapes the mesh or the noise changes (subdivision, noise, tangent field, the
//! surface window, the cached contrast), so that the window never waits for it. Each
//! request carries a generation number; only the newest pending request is built.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use gabornorm::Result;
use gabornorm::contrast::surface::{Gather, SurfaceWindow};
use gabornorm::contrast::{Window, landing_points};
use gabornorm::gpu::{GpuContext, GpuRenderOptions, GpuRenderer, MeshData, RenderInputs};
use gabornorm::mesh::{LoadOptions, Mesh};
use gabornorm::noise::SurfacePoint;
use gabornorm::pipeline::configure;
use gabornorm::progress::NoProgress;
use gabornorm::render::Scene;

use crate::cli::render::LookArgs;

/// What to build.
pub struct Request {
    pub generation: u64,
    /// A mesh file to load; `None` rebuilds the current mesh.
    pub file: Option<PathBuf>,
    pub look: LookArgs,
    /// Where the surface window gathers: [`Gather::EveryVertex`] lets the real-time mode
    /// estimate in the vertex stage (a window gathered at nodes runs compute passes).
    pub gather: Gather,
}

/// A renderer ready to draw.
pub struct Built {
    pub generation: u64,
    pub path: PathBuf,
    pub renderer: Arc<GpuRenderer>,
    /// Unique edges, for the wireframe overlay.
    pub edges: Vec<[u32; 2]>,
    /// Triangles subdivision added.
    pub triangles_added: usize,
    pub seconds: f32,
}

/// What the worker reports.
pub enum Report {
    Built(Box<Built>),
    /// A request failed (one line); the current mesh and renderer stay.
    Failed {
        generation: u64,
        message: String,
    },
}

/// The worker thread and its channels.
pub struct Worker {
    requests: Sender<Request>,
    reports: Receiver<Report>,
    /// What the worker is doing now (empty when idle), for the UI.
    pub status: Arc<Mutex<String>>,
}

impl Worker {
    pub fn start(context: GpuContext, options: LoadOptions) -> Worker {
        let (requests, inbox) = channel::<Request>();
        let (outbox, reports) = channel();
        let status = Arc::new(Mutex::new(String::new()));
        let shared = status.clone();
        std::thread::spawn(move || {
            let mut current: Option<(PathBuf, Mesh)> = None;
            while let Ok(mut request) = inbox.recv() {
                // A burst of slider moves: build only the last.
                while let Ok(newer) = inbox.recv_timeout(Duration::from_millis(60)) {
                    // A file request is never dropped for a rebuild of the old mesh.
                    let file = newer.file.clone().or(request.file.take());
                    request = Request { file, ..newer };
                }
                let generation = request.generation;
                let report = match build(&context, &options, &mut current, request, &shared) {
                    Ok(built) => Report::Built(Box::new(built)),
                    Err(e) => Report::Failed {
                        generation,
                        message: e.describe(crate::cli::remedy),
                    },
                };
                shared.lock().unwrap_or_else(|e| e.into_inner()).clear();
                if outbox.send(report).is_err() {
                    break;
                }
            }
        });
        Worker {
            requests,
            reports,
            status,
        }
    }

    pub fn request(&self, request: Request) {
        let _ = self.requests.send(request);
    }

    /// The next report, if one is ready.
    pub fn poll(&self) -> Option<Report> {
        self.reports.try_recv().ok()
    }
}

fn build(
    context: &GpuContext,
    options: &LoadOptions,
    current: &mut Option<(PathBuf, Mesh)>,
    request: Request,
    status: &Mutex<String>,
) -> Result<Built> {
    let start = Instant::now();
    let say = |what: String| *status.lock().unwrap_or_else(|e| e.into_inner()) = what;
    let job = request.look.job()?;
    let (path, mesh) = match &request.file {
        Some(path) => {
            say(format!("loading {}", path.display()));
            (path.clone(), Mesh::load_with(path, options)?)
        }
        None => match current {
            Some((path, mesh)) => (path.clone(), mesh.clone()),
            None => {
                return Err(gabornorm::Error::param("no mesh loaded yet"));
            }
        },
    };
    say(format!(
        "{}: subdividing, noise, tangent field",
        path.display()
    ));
    let mut configured = configure(mesh.clone(), &job).map_err(|e| e.in_file(&path))?;
    if !configured.shaded.layers.is_empty() {
        // The GPU estimates the first layer's contrast; the others' are vertex attributes.
        say(format!("{}: the layers' contrast", path.display()));
        let scene = Scene::new(&configured.shaded.mesh);
        configured
            .shaded
            .compute_layer_contrast(Some(&scene), &NoProgress)?;
    }
    let shaded = &configured.shaded;
    let landing = (configured.contrast.window == Window::Tangent
        && configured.contrast.iterations > 1)
        .then(|| {
            say(format!("{}: landing points", path.display()));
            let points: Vec<SurfacePoint> = (0..shaded.mesh.positions.len())
                .map(|i| shaded.vertex_point(i))
                .collect();
            landing_points(
                &Scene::new(&shaded.mesh),
                &points,
                &configured.contrast,
                &NoProgress,
            )
        });
    say(format!("{}: contrast window, upload", path.display()));
    let data = MeshData::shaded(shaded);
    let window = match configured.contrast.window {
        Window::Surface { spacing } => Some(SurfaceWindow::build_with(
            &data.shading_points(),
            &shaded.mesh.triangles,
            configured.contrast.stationarity,
            spacing * configured.contrast.stationarity,
            request.gather,
        )?),
        Window::Tangent => None,
    };
    let renderer = GpuRenderer::with_options(
        context,
        RenderInputs {
            mesh: data,
            noise: &shaded.noise,
            contrast: configured.contrast,
            surface_window: window.as_ref(),
            landing: landing.as_deref(),
        },
        GpuRenderOptions::default(),
    )
    .map_err(|e| e.in_file(&path))?;
    let mut edges: Vec<[u32; 2]> = shaded
        .mesh
        .triangles
        .iter()
        .flat_map(|t| [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]])
        .map(|[a, b]| [a.min(b), a.max(b)])
        .collect();
    edges.sort_unstable();
    edges.dedup();
    if request.file.is_some() {
        *current = Some((path.clone(), mesh));
    }
    Ok(Built {
        generation: request.generation,
        path,
        renderer: Arc::new(renderer),
        edges,
        triangles_added: configured.added_triangles,
        seconds: start.elapsed().as_secs_f32(),
    })
}

//! Several independent runs (one task, several seeds, say) whose generations are evaluated
//! together: each run's search loop runs in its own thread as it would alone, and every
//! evaluation it asks for goes to one backend, which evaluates the requests of all the runs
//! waiting at once in one go ([`Backend::evaluate_batches`]: one parallel pass of the CPU's
//! lanes, one GPU dispatch). A rollout's bits do not depend on the rollouts beside it, so every
//! run is the run it would be alone, checkpoint for checkpoint; each keeps its own directory, and
//! each resumes alone or with the others.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, Sender, channel};

use crate::backend::{Backend, BackendError, Evaluated, LaneWidth, TracedRollout, WorldBatch};
use crate::task::problem::Problem;
use crate::task::system::System;

use crate::run::{Checkpoint, GenerationRow, OptimizeOptions, RunError, RunOutcome};

/// One of the runs: a new one, or the continuation of the run in a directory.
#[derive(Clone, Debug)]
pub enum RunStart {
    New(Box<OptimizeOptions>),
    Resume(PathBuf),
}

/// Called from run `i`'s thread after each of its generations (its checkpoint saved); returning
/// false interrupts that run, as [`crate::run::OnGeneration`] does.
pub type OnRunGeneration<'a> = dyn Fn(usize, &GenerationRow, &Checkpoint) -> bool + Sync + 'a;

/// What a run's thread asks of the shared backend: an evaluation (what `evaluate_worlds` takes)
/// or one traced rollout (what `trajectory_in` takes).
enum Request {
    Evaluate(Evaluation),
    Trajectory {
        problem: Box<Problem>,
        world: Box<System>,
        params: Vec<f64>,
    },
}

struct Evaluation {
    run: usize,
    problem: Box<Problem>,
    worlds: Vec<System>,
    candidates: Vec<Vec<f64>>,
}

impl Evaluation {
    fn batch(&self) -> WorldBatch<'_> {
        WorldBatch {
            problem: &self.problem,
            worlds: &self.worlds,
            candidates: &self.candidates,
        }
    }
}

enum Message {
    Ask(usize, Request),
    /// The run's thread has ended (also when it panicked).
    Done,
}

enum Reply {
    Evaluated(Result<Evaluated, BackendError>),
    Trajectory(Box<Result<TracedRollout, BackendError>>),
}

/// Runs every one of `runs` to its end (or its interruption) on `backend`, their evaluations
/// together; one outcome per run, in order.
pub fn run_together(
    runs: &[RunStart],
    backend: &mut dyn Backend,
    on_generation: &OnRunGeneration,
) -> Vec<Result<RunOutcome, RunError>> {
    let (to_backend, asks) = channel::<Message>();
    let name = backend.name();
    let (cpu_threads, cpu_lanes) = (backend.cpu_threads(), backend.cpu_lanes());
    std::thread::scope(|scope| {
        let mut replies = vec![];
        let handles: Vec<_> = runs
            .iter()
            .enumerate()
            .map(|(i, start)| {
                let (reply_to, reply) = channel();
                replies.push(reply_to);
                let mut client = Client {
                    index: i,
                    name: name.clone(),
                    cpu_threads,
                    cpu_lanes,
                    asks: to_backend.clone(),
                    replies: reply,
                };
                scope.spawn(move || {
                    let _done = DoneOnDrop(client.asks.clone());
                    let mut on_row =
                        |row: &GenerationRow, ck: &Checkpoint| on_generation(i, row, ck);
                    match start {
                        RunStart::New(opts) => crate::run::optimize(opts, &mut client, &mut on_row),
                        RunStart::Resume(dir) => crate::run::resume(dir, &mut client, &mut on_row),
                    }
                })
            })
            .collect();
        drop(to_backend);
        serve(backend, &asks, &replies, runs.len());
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            })
            .collect()
    })
}

/// Answers the runs' requests: whenever every run still going waits on one, all of them at once.
fn serve(
    backend: &mut dyn Backend,
    asks: &Receiver<Message>,
    replies: &[Sender<Reply>],
    runs: usize,
) {
    let mut going = runs;
    let mut waiting: Vec<(usize, Request)> = vec![];
    while going > 0 {
        match asks.recv() {
            Ok(Message::Ask(i, request)) => waiting.push((i, request)),
            Ok(Message::Done) => going -= 1,
            Err(_) => return,
        }
        if waiting.is_empty() || waiting.len() < going {
            continue;
        }
        let mut evaluations = vec![];
        for (i, request) in waiting.drain(..) {
            match request {
                Request::Evaluate(e) => evaluations.push(e),
                Request::Trajectory {
                    problem,
                    world,
                    params,
                } => {
                    let traced = backend.trajectory_in(&problem, &world, &params);
                    let _ = replies[i].send(Reply::Trajectory(Box::new(traced)));
                }
            }
        }
        if evaluations.is_empty() {
            continue;
        }
        let batches: Vec<WorldBatch> = evaluations.iter().map(Evaluation::batch).collect();
        match backend.evaluate_batches(&batches) {
            Ok(results) => {
                for (e, result) in evaluations.iter().zip(results) {
                    let _ = replies[e.run].send(Reply::Evaluated(Ok(result)));
                }
            }
            Err(_) => {
                // One run's batch may fail where the others' would not (a batch too large for
                // the device, say): each is evaluated alone, and fails or not alone.
                for (e, b) in evaluations.iter().zip(&batches) {
                    let result = backend.evaluate_worlds(b.problem, b.worlds, b.candidates);
                    let _ = replies[e.run].send(Reply::Evaluated(result));
                }
            }
        }
    }
}

/// Tells the backend's side that a run's thread has ended, however it ended.
struct DoneOnDrop(Sender<Message>);

impl Drop for DoneOnDrop {
    fn drop(&mut self) {
        let _ = self.0.send(Message::Done);
    }
}

/// A run's view of the shared backend: each call waits until the backend has evaluated it with
/// the other runs' requests.
struct Client {
    index: usize,
    name: String,
    cpu_threads: Option<usize>,
    cpu_lanes: Option<LaneWidth>,
    asks: Sender<Message>,
    replies: Receiver<Reply>,
}

impl Client {
    fn ask(&self, request: Request) -> Result<Reply, BackendError> {
        let gone = || BackendError::Together("the shared backend stopped".into());
        self.asks
            .send(Message::Ask(self.index, request))
            .map_err(|_| gone())?;
        self.replies.recv().map_err(|_| gone())
    }
}

impl Backend for Client {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn cpu_threads(&self) -> Option<usize> {
        self.cpu_threads
    }

    fn cpu_lanes(&self) -> Option<LaneWidth> {
        self.cpu_lanes
    }

    fn evaluate_worlds(
        &mut self,
        problem: &Problem,
        worlds: &[System],
        candidates: &[Vec<f64>],
    ) -> Result<Evaluated, BackendError> {
        let request = Request::Evaluate(Evaluation {
            run: self.index,
            problem: Box::new(problem.clone()),
            worlds: worlds.to_vec(),
            candidates: candidates.to_vec(),
        });
        match self.ask(request)? {
            Reply::Evaluated(r) => r,
            Reply::Trajectory(_) => unreachable!("an evaluation's reply"),
        }
    }

    fn trajectory_in(
        &mut self,
        problem: &Problem,
        world: &System,
        params: &[f64],
    ) -> Result<TracedRollout, BackendError> {
        let request = Request::Trajectory {
            problem: Box::new(problem.clone()),
            world: Box::new(world.clone()),
            params: params.to_vec(),
        };
        match self.ask(request)? {
            Reply::Trajectory(r) => *r,
            Reply::Evaluated(_) => unreachable!("a trajectory's reply"),
        }
    }
}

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
    /// Run `i`'s thread has ended (also when it panicked).
    Done(usize),
}

enum Reply {
    Evaluated(Result<Evaluated, BackendError>),
    Trajectory(Box<Result<TracedRollout, BackendError>>),
}

/// Where the runs come from when they do not all start at once ([`run_fed`]): a run may wait
/// for another to end (a warm start from its motion, say).
pub trait Feed {
    /// The next run to start now, if one is ready; None while none is (one may become ready when
    /// a run going ends). Runs are numbered in the order this gives them, from 0.
    fn next(&mut self) -> Option<RunStart>;
    /// Run `i` ended (finished, interrupted or failed).
    fn ended(&mut self, i: usize, outcome: Result<RunOutcome, RunError>);
}

/// A fixed list of runs, all ready at once; their outcomes in order.
struct ListFeed<'a> {
    runs: &'a [RunStart],
    started: usize,
    outcomes: Vec<Option<Result<RunOutcome, RunError>>>,
}

impl Feed for ListFeed<'_> {
    fn next(&mut self) -> Option<RunStart> {
        let start = self.runs.get(self.started)?.clone();
        self.started += 1;
        Some(start)
    }

    fn ended(&mut self, i: usize, outcome: Result<RunOutcome, RunError>) {
        self.outcomes[i] = Some(outcome);
    }
}

/// Runs every one of `runs` to its end (or its interruption) on `backend`, their evaluations
/// together; one outcome per run, in order.
pub fn run_together(
    runs: &[RunStart],
    backend: &mut dyn Backend,
    on_generation: &OnRunGeneration,
) -> Vec<Result<RunOutcome, RunError>> {
    let mut feed = ListFeed {
        runs,
        started: 0,
        outcomes: (0..runs.len()).map(|_| None).collect(),
    };
    run_fed(&mut feed, runs.len().max(1), backend, on_generation);
    feed.outcomes
        .into_iter()
        .map(|o| o.expect("every run of the list ran"))
        .collect()
}

/// Runs what `feed` gives, at most `limit` at a time, their evaluations together on `backend`,
/// until nothing is going and the feed has nothing ready. A run that panics is re-raised once
/// every other run has ended.
pub fn run_fed(
    feed: &mut dyn Feed,
    limit: usize,
    backend: &mut dyn Backend,
    on_generation: &OnRunGeneration,
) {
    let (to_backend, asks) = channel::<Message>();
    let shared = Shared {
        name: backend.name(),
        cpu_threads: backend.cpu_threads(),
        cpu_lanes: backend.cpu_lanes(),
    };
    let mut panicked = None;
    std::thread::scope(|scope| {
        let mut threads = Threads {
            scope,
            to_backend,
            shared: &shared,
            on_generation,
            replies: vec![],
            handles: vec![],
        };
        let mut going = 0;
        let fill = |threads: &mut Threads<'_, '_>, feed: &mut dyn Feed, going: &mut usize| {
            while *going < limit.max(1) {
                let Some(start) = feed.next() else { break };
                threads.spawn(start);
                *going += 1;
            }
        };
        fill(&mut threads, feed, &mut going);
        let mut waiting: Vec<(usize, Request)> = vec![];
        while going > 0 {
            match asks.recv() {
                Ok(Message::Ask(i, request)) => waiting.push((i, request)),
                Ok(Message::Done(i)) => {
                    going -= 1;
                    let handle = threads.handles[i].take().expect("a run ends once");
                    match handle.join() {
                        Ok(outcome) => feed.ended(i, outcome),
                        Err(panic) => {
                            panicked.get_or_insert(panic);
                        }
                    }
                    fill(&mut threads, feed, &mut going);
                }
                Err(_) => break,
            }
            if waiting.is_empty() || waiting.len() < going {
                continue;
            }
            serve(backend, std::mem::take(&mut waiting), &threads.replies);
        }
    });
    if let Some(panic) = panicked {
        std::panic::resume_unwind(panic);
    }
}

/// What every run's client reports of the shared backend.
struct Shared {
    name: String,
    cpu_threads: Option<usize>,
    cpu_lanes: Option<LaneWidth>,
}

type Handle<'scope> = std::thread::ScopedJoinHandle<'scope, Result<RunOutcome, RunError>>;

/// The runs' threads: each runs its search loop against a [`Client`] of the shared backend.
struct Threads<'scope, 'env> {
    scope: &'scope std::thread::Scope<'scope, 'env>,
    to_backend: Sender<Message>,
    shared: &'env Shared,
    on_generation: &'env OnRunGeneration<'env>,
    replies: Vec<Sender<Reply>>,
    handles: Vec<Option<Handle<'scope>>>,
}

impl<'scope, 'env> Threads<'scope, 'env> {
    fn spawn(&mut self, start: RunStart) {
        let i = self.handles.len();
        let (reply_to, reply) = channel();
        self.replies.push(reply_to);
        let mut client = Client {
            index: i,
            name: self.shared.name.clone(),
            cpu_threads: self.shared.cpu_threads,
            cpu_lanes: self.shared.cpu_lanes,
            asks: self.to_backend.clone(),
            replies: reply,
        };
        let on_generation = self.on_generation;
        self.handles.push(Some(self.scope.spawn(move || {
            let _done = DoneOnDrop(client.asks.clone(), i);
            let mut on_row = |row: &GenerationRow, ck: &Checkpoint| on_generation(i, row, ck);
            match start {
                RunStart::New(opts) => crate::run::optimize(&opts, &mut client, &mut on_row),
                RunStart::Resume(dir) => crate::run::resume(&dir, &mut client, &mut on_row),
            }
        })));
    }
}

/// Answers the requests of every run still going (each waits on one), the evaluations in one go.
fn serve(backend: &mut dyn Backend, waiting: Vec<(usize, Request)>, replies: &[Sender<Reply>]) {
    let mut evaluations = vec![];
    for (i, request) in waiting {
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
        return;
    }
    let batches: Vec<WorldBatch> = evaluations.iter().map(Evaluation::batch).collect();
    match backend.evaluate_batches(&batches) {
        Ok(results) => {
            for (e, result) in evaluations.iter().zip(results) {
                let _ = replies[e.run].send(Reply::Evaluated(Ok(result)));
            }
        }
        Err(_) => {
            // One run's batch may fail where the others' would not (a batch too large for the
            // device, say): each is evaluated alone, and fails or not alone.
            for (e, b) in evaluations.iter().zip(&batches) {
                let result = backend.evaluate_worlds(b.problem, b.worlds, b.candidates);
                let _ = replies[e.run].send(Reply::Evaluated(result));
            }
        }
    }
}

/// Tells the backend's side that a run's thread has ended, however it ended.
struct DoneOnDrop(Sender<Message>, usize);

impl Drop for DoneOnDrop {
    fn drop(&mut self) {
        let _ = self.0.send(Message::Done(self.1));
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

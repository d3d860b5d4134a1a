//! Job files for the cluster's own scheduler: a Slurm array script (`library slurm`) and a
//! Kubernetes Indexed Job manifest (`library k8s`), one array task or completion index per shard,
//! each writing its own shard directory for `library merge`.

use std::path::Path;

use crate::library::spec::LibrarySpec;

/// What the Slurm script asks for.
#[derive(Clone, Debug)]
pub struct SlurmOptions {
    /// The `hyq-gpu` binary the tasks run (absolute).
    pub binary: String,
    /// The spec (absolute) and the library's output folder (absolute): shards go to OUT/shards/I,
    /// logs to OUT/logs.
    pub spec: String,
    pub out: String,
    pub shards: usize,
    pub cpus_per_task: usize,
    pub time: Option<String>,
    pub partition: Option<String>,
    /// One GPU per task (`--gres=gpu:1`, `--backend gpu`).
    pub gpu: bool,
}

/// A shell word in single quotes.
fn quoted(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The sbatch array script.
pub fn slurm_script(spec: &LibrarySpec, o: &SlurmOptions) -> String {
    let mut s = String::new();
    s.push_str("#!/bin/bash\n");
    s.push_str(&format!(
        "# Written by `hyq-gpu library slurm`: library '{}', {} entries in {} shards, one array task \
         per shard.\n",
        spec.name,
        spec.entries.len(),
        o.shards
    ));
    s.push_str("# Submit:  sbatch THIS_FILE\n");
    s.push_str(&format!(
        "# Merge:   {} library merge {} {}/shards/*   (when every task is done; or submit it\n\
         #          with --dependency=afterany:JOBID)\n",
        quoted(&o.binary),
        quoted(&o.out),
        quoted(&o.out)
    ));
    s.push_str(
        "# A task killed (scancel, pre-emption, a time limit) resumes where it was when submitted\n\
         # again: sbatch --array=I THIS_FILE. Shard I always holds the same entries.\n",
    );
    let name: String = spec
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '-'
            }
        })
        .collect();
    s.push_str(&format!("#SBATCH --job-name=hyq-{name}\n"));
    s.push_str(&format!("#SBATCH --array=0-{}\n", o.shards - 1));
    s.push_str("#SBATCH --ntasks=1\n");
    s.push_str(&format!("#SBATCH --cpus-per-task={}\n", o.cpus_per_task));
    // Quoted (a space in the path), and a % in it is not one of Slurm's patterns.
    s.push_str(&format!(
        "#SBATCH --output=\"{}/logs/shard-%a.log\"\n",
        o.out.replace('%', "%%").replace('"', "\\\"")
    ));
    s.push_str("#SBATCH --open-mode=append\n");
    s.push_str("#SBATCH --requeue\n");
    if let Some(t) = &o.time {
        s.push_str(&format!("#SBATCH --time={t}\n"));
    }
    if let Some(p) = &o.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if o.gpu {
        s.push_str("#SBATCH --gres=gpu:1\n");
    }
    s.push_str("set -euo pipefail\n");
    // `warm_across_shards`: what the other shards have solved when an entry starts.
    let warm = if spec.warm_across_shards {
        format!(" --warm-from {}/shards", quoted(&o.out))
    } else {
        String::new()
    };
    s.push_str(&format!(
        "exec {} library run {} --out {}/shards/\"$SLURM_ARRAY_TASK_ID\" --shard \"$SLURM_ARRAY_TASK_ID/{}\"{warm} \
         --backend {} --threads \"${{SLURM_CPUS_PER_TASK:-0}}\" --no-progress-bar\n",
        quoted(&o.binary),
        quoted(&o.spec),
        quoted(&o.out),
        o.shards,
        if o.gpu { "gpu" } else { "cpu" }
    ));
    s
}

/// What the Kubernetes manifest asks for.
#[derive(Clone, Debug)]
pub struct K8sOptions {
    /// A container image with `hyq-gpu` on its PATH.
    pub image: String,
    /// The PersistentVolumeClaim every pod mounts at /data (ReadWriteMany: the shards write
    /// beside each other).
    pub claim: String,
    /// The library's folder on the volume: shards go to /data/OUT/shards/I.
    pub out: String,
    pub shards: usize,
    pub cpus: usize,
    pub gpu: bool,
}

/// A DNS-1123 label from `name` (lowercase letters, digits, '-'; at most 50 here).
fn dns_label(name: &str) -> String {
    let mut s: String = name
        .to_ascii_lowercase()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    s.truncate(50);
    let s = s.trim_matches('-').to_string();
    if s.is_empty() { "library".into() } else { s }
}

/// The manifest: a ConfigMap with the spec's text (byte for byte, so every shard has its hash)
/// and an Indexed Job with one completion per shard.
pub fn k8s_manifest(spec: &LibrarySpec, spec_text: &str, o: &K8sOptions) -> String {
    let name = format!("hyq-{}", dns_label(&spec.name));
    let mut m = String::new();
    m.push_str(&format!(
        "# Written by `hyq-gpu library k8s`: library '{}', {} entries in {} shards, one completion\n\
         # index per shard. Apply: kubectl apply -f THIS_FILE. Merge when the Job completes (from a\n\
         # pod or machine that mounts the volume): hyq-gpu library merge /data/{out}/merged\n\
         # /data/{out}/shards/*. A pod that fails or is evicted is retried and resumes its shard.\n",
        spec.name,
        spec.entries.len(),
        o.shards,
        out = o.out
    ));
    m.push_str("apiVersion: v1\nkind: ConfigMap\nmetadata:\n");
    // A double-quoted scalar keeps the text byte for byte (a block scalar would not).
    m.push_str(&format!(
        "  name: {name}-spec\ndata:\n  spec.toml: {}\n",
        json_string(spec_text)
    ));
    m.push_str("---\napiVersion: batch/v1\nkind: Job\nmetadata:\n");
    m.push_str(&format!("  name: {name}\nspec:\n"));
    m.push_str("  completionMode: Indexed\n");
    m.push_str(&format!(
        "  completions: {}\n  parallelism: {}\n",
        o.shards, o.shards
    ));
    m.push_str(&format!("  backoffLimit: {}\n", 3 * o.shards));
    m.push_str("  template:\n    spec:\n      restartPolicy: OnFailure\n      containers:\n");
    m.push_str("        - name: shard\n");
    m.push_str(&format!("          image: {}\n", json_string(&o.image)));
    let warm = if spec.warm_across_shards {
        format!(" --warm-from /data/{}/shards", o.out)
    } else {
        String::new()
    };
    let command = format!(
        "exec hyq-gpu library run /spec/spec.toml --out /data/{}/shards/$JOB_COMPLETION_INDEX \
         --shard $JOB_COMPLETION_INDEX/{}{warm} --backend {} --threads {} --no-progress-bar",
        o.out,
        o.shards,
        if o.gpu { "gpu" } else { "cpu" },
        o.cpus
    );
    m.push_str(&format!(
        "          command: [\"sh\", \"-c\", {}]\n",
        json_string(&command)
    ));
    m.push_str("          resources:\n            requests:\n");
    m.push_str(&format!("              cpu: \"{}\"\n", o.cpus));
    if o.gpu {
        m.push_str("            limits:\n              nvidia.com/gpu: 1\n");
    }
    m.push_str("          volumeMounts:\n");
    m.push_str("            - { name: spec, mountPath: /spec, readOnly: true }\n");
    m.push_str("            - { name: data, mountPath: /data }\n");
    m.push_str("      volumes:\n");
    m.push_str(&format!(
        "        - name: spec\n          configMap:\n            name: {name}-spec\n"
    ));
    m.push_str(&format!(
        "        - name: data\n          persistentVolumeClaim:\n            claimName: {}\n",
        json_string(&o.claim)
    ));
    m
}

/// A YAML double-quoted scalar (JSON's string syntax is YAML's).
fn json_string(s: &str) -> String {
    serde_json::to_string(s).expect("a string serialises")
}

/// Files a spec names besides built-in tasks (task files, robot files, URDFs): on a cluster they
/// must be where every node finds them.
pub fn named_files(spec: &LibrarySpec) -> Vec<String> {
    let mut files = std::collections::BTreeSet::new();
    for e in &spec.entries {
        if Path::new(&e.template).is_absolute() {
            files.insert(e.template.clone());
        }
        if let Some(r) = &e.robot.robot
            && Path::new(r).is_absolute()
        {
            files.insert(r.clone());
        }
        if let Some(u) = &e.robot.urdf {
            files.insert(u.display().to_string());
        }
    }
    files.into_iter().collect()
}

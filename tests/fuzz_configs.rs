//! A seeded mutation tester over the shipped scenes (`configs/*.toml`): values replaced by
//! 0, −1, ±1e308, 1e−300, nan, ±inf or a value of the wrong type, lines deleted, cut short
//! or repeated. The real binary runs `eval --json` on every mutant and `run --max-iters 30`
//! on some of the small scenes' mutants. It fails on a panic, a signal, a process still
//! running after its time limit (killed), an exit status outside {0, 2, 3, 4} (1 only with a
//! message), a refusal (exit 2) whose message does not name the file and the field, or a
//! non-finite number in any output.
//!
//! Every defect this tester found is a fixed regression case in `tests/fuzz_corpus.txt`.

use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The seed of the mutant series and their number; change them only together with the
/// figures in the README. FUZZ_SEED and FUZZ_MUTANTS override them, to explore.
const SEED: u64 = 14;
const MUTANTS: usize = 1200;

fn env_or(name: &str, default: u64) -> u64 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}
/// One in RUN_EVERY mutants of a small scene also runs 30 iterations.
const RUN_EVERY: usize = 10;
/// Scenes with more points than this only get `eval` (a 30-iteration run of the paper's
/// 68k-point d-cone takes 40 s; its eval 0.5 s).
const RUN_MAX_POINTS: usize = 5_000;
/// A process is killed as hung after this much CPU time (user + system, all its threads;
/// the slowest accepted eval, of the 68k-point scene, takes about 1 s). CPU time rather than
/// wall time, so that a loaded machine does not make slow processes look hung; wall time
/// still ends one at WALL_LIMIT.
const EVAL_LIMIT: Duration = Duration::from_secs(10);
/// Shipped scenes larger than this are not mutated: building the 1,000,519-point
/// `dcone-million.toml` and evaluating it once takes about 16 s of CPU, past EVAL_LIMIT,
/// and its fields are those of `dcone.toml`, which is mutated.
const FUZZ_MAX_POINTS: usize = 200_000;
const RUN_LIMIT: Duration = Duration::from_secs(30);
const WALL_LIMIT: Duration = Duration::from_secs(300);

const REPLACEMENTS: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "-1e308",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "-0.0",
    "9223372036854775807",
    "\"text\"",
    "\"auto\"",
    "true",
    "[1, 2]",
    "{ a = 1 }",
];

/// One line of a scene file: its table path (`lattice.density[1]`), key, and where its value
/// lies in the line.
#[derive(Clone, Debug)]
struct Line {
    text: String,
    table: String,
    key: Option<String>,
    value: Option<(usize, usize)>,
}

impl Line {
    fn path(&self) -> String {
        match &self.key {
            Some(k) if self.table.is_empty() => k.clone(),
            Some(k) => format!("{}.{k}", self.table),
            None => self.table.clone(),
        }
    }
}

fn parse_lines(text: &str) -> Vec<Line> {
    let mut table = String::new();
    let mut arrays: std::collections::HashMap<String, usize> = Default::default();
    let mut out = Vec::new();
    for raw in text.lines() {
        let t = raw.trim_start();
        let mut line = Line { text: raw.to_string(), table: table.clone(), key: None, value: None };
        if let Some(rest) = t.strip_prefix("[[") {
            let name = rest.split("]]").next().unwrap().trim().to_string();
            let i = arrays.entry(name.clone()).or_insert(0);
            table = format!("{name}[{i}]");
            *i += 1;
            line.table = table.clone();
        } else if let Some(rest) = t.strip_prefix('[') {
            table = rest.split(']').next().unwrap().trim().to_string();
            line.table = table.clone();
        } else if !t.is_empty() && !t.starts_with('#') {
            if let Some(eq) = raw.find('=') {
                line.key = Some(raw[..eq].trim().to_string());
                let start = eq + 1 + (raw[eq + 1..].len() - raw[eq + 1..].trim_start().len());
                // The value ends at a '#' outside a string, or at the end of the line.
                let mut in_str = false;
                let mut end = raw.len();
                for (i, c) in raw.char_indices().skip_while(|(i, _)| *i < start) {
                    match c {
                        '"' => in_str = !in_str,
                        '#' if !in_str => {
                            end = i;
                            break;
                        }
                        _ => {}
                    }
                }
                let end = start + raw[start..end].trim_end().len();
                line.value = Some((start, end));
            }
        }
        out.push(line);
    }
    out
}

/// What a mutant changed, for the message check.
#[derive(Clone, Debug)]
struct Edit {
    #[allow(dead_code)] // shown in failure reports
    line: usize,
    kind: String,
    table: String,
    key: Option<String>,
}

#[derive(Clone, Debug)]
struct Mutant {
    config: PathBuf,
    text: String,
    edits: Vec<Edit>,
    run: bool,
}

fn mutate_once(lines: &mut Vec<Line>, rng: &mut impl Rng) -> Edit {
    loop {
        let i = rng.gen_range(0..lines.len());
        let l = lines[i].clone();
        if l.text.trim().is_empty() || l.text.trim_start().starts_with('#') {
            continue;
        }
        let edit = |kind: String| Edit { line: i + 1, kind, table: l.table.clone(), key: l.key.clone() };
        let roll = rng.gen_range(0..100);
        if roll < 70 {
            if let Some((a, b)) = l.value {
                let v = REPLACEMENTS[rng.gen_range(0..REPLACEMENTS.len())];
                lines[i].text = format!("{}{v}{}", &l.text[..a], &l.text[b..]);
                lines[i].value = None;
                return edit(format!("value → {v}"));
            }
            continue;
        } else if roll < 85 {
            lines.remove(i);
            return edit("line deleted".into());
        } else if roll < 95 {
            let chars: Vec<char> = l.text.chars().collect();
            if chars.len() < 2 {
                continue;
            }
            let cut = rng.gen_range(1..chars.len());
            lines[i].text = chars[..cut].iter().collect();
            lines[i].value = None;
            return edit(format!("line cut after {cut} characters"));
        } else {
            lines.insert(i + 1, l.clone());
            return edit("line repeated".into());
        }
    }
}

fn mutants(configs: &[(PathBuf, String, usize)], seed: u64, count: usize) -> Vec<Mutant> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    (0..count)
        .map(|n| {
            let (path, text, points) = &configs[n % configs.len()];
            let mut lines = parse_lines(text);
            let count = if rng.gen_range(0..100) < 15 { 2 } else { 1 };
            let edits: Vec<Edit> = (0..count).map(|_| mutate_once(&mut lines, &mut rng)).collect();
            let text = lines.iter().map(|l| l.text.as_str()).collect::<Vec<_>>().join("\n") + "\n";
            Mutant { config: path.clone(), text, edits, run: *points <= RUN_MAX_POINTS && n % RUN_EVERY == 0 }
        })
        .collect()
}

/// The binary under test: this build's, or THINSHEET_BIN (to measure the tester on another
/// build, e.g. one from before a fix).
fn binary() -> PathBuf {
    std::env::var_os("THINSHEET_BIN").map(PathBuf::from).unwrap_or_else(|| env!("CARGO_BIN_EXE_thinsheet").into())
}

/// Outcome of one process: exit status (None: killed by a signal), stdout, stderr, seconds.
struct Outcome {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    seconds: f64,
    timed_out: bool,
}

fn run_limited(args: &[&str], dir: &Path, tag: &str, limit: Duration) -> Outcome {
    let (out_path, err_path) = (dir.join(format!("{tag}.stdout")), dir.join(format!("{tag}.stderr")));
    let t0 = Instant::now();
    let mut child = Command::new(binary())
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_path).unwrap())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .unwrap();
    let mut timed_out = false;
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        let cpu = cpu_time(child.id()).unwrap_or_else(|| t0.elapsed());
        if cpu > limit || t0.elapsed() > WALL_LIMIT {
            timed_out = true;
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Outcome {
        code: status.code(),
        stdout: std::fs::read_to_string(&out_path).unwrap_or_default(),
        stderr: std::fs::read_to_string(&err_path).unwrap_or_default(),
        seconds: t0.elapsed().as_secs_f64(),
        timed_out,
    }
}

/// CPU time of a live process from /proc/PID/stat (Linux; None elsewhere).
fn cpu_time(pid: u32) -> Option<Duration> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name (which may hold spaces) in parentheses: state is field
    // 3, utime and stime fields 14 and 15, in clock ticks (USER_HZ = 100 on Linux).
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: u64 = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
    Some(Duration::from_millis(ticks * 10))
}

fn is_word_in(word: &str, text: &str) -> bool {
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    text.match_indices(word).any(|(i, _)| {
        let before = text[..i].chars().next_back().is_none_or(|c| !ident(c));
        let after = text[i + word.len()..].chars().next().is_none_or(|c| !ident(c));
        before && after
    })
}

/// Does a refusal name one of the edited fields (or, for a broken line, its line number)?
fn names_the_field(msg: &str, edits: &[Edit]) -> bool {
    edits.iter().any(|e| {
        let path = match &e.key {
            Some(k) if e.table.is_empty() => k.clone(),
            Some(k) => format!("{}.{k}", e.table),
            None => e.table.clone(),
        };
        let array = e.table.split('[').next().unwrap_or("");
        let structural = !e.kind.starts_with("value");
        (!path.is_empty() && msg.contains(&path))
            || (!e.table.is_empty() && msg.contains(&format!("`{}", e.table)))
            || (e.table.contains('[') && msg.contains(array))
            || e.key.as_deref().is_some_and(|k| is_word_in(k, msg))
            || (structural && (msg.contains("line ") || (!e.table.is_empty() && msg.contains(&e.table))))
    })
}

/// Tokens a float formatter writes for non-finite values.
fn non_finite_token(text: &str) -> Option<String> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '+' || c == '-'))
        .map(|t| t.trim_start_matches(['+', '-']).to_ascii_lowercase())
        .find(|t| t == "nan" || t == "inf" || t == "infinity")
}

/// Keys of `eval --json` that are legitimately null (absent for the scene's loading or rim).
const NULLABLE: &[&str] = &["spacing_rim", "wall_cp", "xi", "push_offset", "density_ratio_rim", "rim_material_radius"];

fn null_paths(v: &serde_json::Value, at: &str, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Null => out.push(at.to_string()),
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                null_paths(x, &format!("{at}.{k}"), out)
            }
        }
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                null_paths(x, &format!("{at}[{i}]"), out)
            }
        }
        _ => {}
    }
}

/// The common checks on one process; `Err` describes the defect.
fn check_process(o: &Outcome, file: &str, edits: &[Edit], what: &str) -> Result<(), String> {
    if o.timed_out {
        return Err(format!("{what}: still running after {:.0} s (killed; CPU or wall limit)", o.seconds));
    }
    let code = o.code.ok_or_else(|| format!("{what}: killed by a signal; stderr: {}", o.stderr))?;
    if o.stderr.contains("panicked") {
        return Err(format!("{what}: panicked (exit {code}): {}", o.stderr));
    }
    match code {
        0 | 3 | 4 => Ok(()),
        1 if o.stderr.contains("error: ") => Ok(()),
        2 => {
            if !o.stderr.contains(file) {
                return Err(format!("{what}: refusal does not name the file: {}", o.stderr.trim()));
            }
            if !names_the_field(&o.stderr, edits) {
                return Err(format!("{what}: refusal does not name the field: {}", o.stderr.trim()));
            }
            Ok(())
        }
        c => Err(format!("{what}: exit status {c}: {}", o.stderr.trim())),
    }
}

fn check_eval_json(o: &Outcome) -> Result<(), String> {
    if o.code != Some(0) {
        return Ok(());
    }
    let js: serde_json::Value =
        serde_json::from_str(&o.stdout).map_err(|e| format!("eval --json: stdout is not JSON ({e}): {}", o.stdout))?;
    let mut nulls = Vec::new();
    null_paths(&js, "", &mut nulls);
    nulls.retain(|p| !NULLABLE.iter().any(|k| p == &format!(".resolved.{k}")));
    if !nulls.is_empty() {
        return Err(format!("eval --json: non-finite (null) numbers at {nulls:?}"));
    }
    Ok(())
}

fn check_run_outputs(o: &Outcome, out: &Path) -> Result<(), String> {
    let Ok(entries) = std::fs::read_dir(out) else { return Ok(()) };
    for entry in entries.flatten() {
        let p = entry.path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name == "checkpoint.bin" {
            let ck = thinsheet::io::checkpoint::Checkpoint::read(&p).map_err(|e| format!("run: {e}"))?;
            if ck.vectors.iter().flatten().any(|v| !v.is_finite()) {
                return Err("run: checkpoint.bin holds non-finite values".into());
            }
        } else if [".csv", ".json", ".vtu", ".svg"].iter().any(|x| name.ends_with(x)) {
            let text = std::fs::read_to_string(&p).map_err(|e| format!("run: {name}: {e}"))?;
            if let Some(t) = non_finite_token(&text) {
                return Err(format!("run: {name} contains `{t}`"));
            }
            if name == "summary.json" && matches!(o.code, Some(0) | Some(3)) {
                let js: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("run: {name}: {e}"))?;
                for k in ["energy_total", "max_force", "rms_force", "deflection", "wall_seconds"] {
                    if !js[k].is_number() {
                        return Err(format!("run: {name}: `{k}` is {} in a run that did not diverge", js[k]));
                    }
                }
            }
        }
    }
    Ok(())
}

/// Runs one mutant (eval, and run when asked); the exit statuses, or the defect.
fn try_mutant(m: &Mutant, dir: &Path, tag: &str, stats: &Stats) -> Result<(Option<i32>, Option<i32>), String> {
    let file = dir.join(format!("{tag}.toml"));
    std::fs::write(&file, &m.text).unwrap();
    let f = file.to_str().unwrap();
    let o = run_limited(&["eval", "--json", f], dir, tag, EVAL_LIMIT);
    stats.record(&o);
    stats.timed(&o, || format!("eval of {tag} ({}: {:?}, exit {:?})", m.config.display(), m.edits, o.code));
    check_process(&o, f, &m.edits, "eval")?;
    check_eval_json(&o)?;
    let mut codes = (o.code, None);
    if m.run {
        let out = dir.join(format!("{tag}.out"));
        let o = run_limited(
            &["run", f, "--out", out.to_str().unwrap(), "--quiet", "--max-iters", "30"],
            dir,
            &format!("{tag}.run"),
            RUN_LIMIT,
        );
        stats.runs.fetch_add(1, Ordering::Relaxed);
        stats.timed(&o, || format!("run of {tag} ({}: {:?}, exit {:?})", m.config.display(), m.edits, o.code));
        check_process(&o, f, &m.edits, "run --max-iters 30")?;
        check_run_outputs(&o, &out)?;
        let _ = std::fs::remove_dir_all(&out);
        codes.1 = o.code;
    }
    Ok(codes)
}

#[derive(Default)]
struct Stats {
    by_code: Mutex<std::collections::BTreeMap<String, usize>>,
    runs: AtomicUsize,
    slowest: Mutex<(f64, String)>,
}
impl Stats {
    fn record(&self, o: &Outcome) {
        let k = o.code.map(|c| c.to_string()).unwrap_or_else(|| "signal".into());
        *self.by_code.lock().unwrap().entry(k).or_insert(0) += 1;
    }
    fn timed(&self, o: &Outcome, what: impl FnOnce() -> String) {
        let mut s = self.slowest.lock().unwrap();
        if o.seconds > s.0 {
            *s = (o.seconds, what());
        }
    }
}

fn shipped_configs() -> Vec<(PathBuf, String, usize)> {
    let mut v: Vec<PathBuf> = std::fs::read_dir("configs")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v.into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            // Points of the lattice the scene will have (an auto lattice's, once resolved).
            let mut cfg = thinsheet::config::SceneConfig::from_toml(&text, "x").unwrap();
            cfg.lattice = thinsheet::lattice::auto::resolve(&cfg).unwrap();
            (p, text, cfg.n_points())
        })
        .filter(|(_, _, points)| *points <= FUZZ_MAX_POINTS)
        .collect()
}

fn threads() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(2).clamp(2, 8)
}

#[test]
fn mutated_shipped_configs_never_panic_hang_or_print_non_finite_numbers() {
    let configs = shipped_configs();
    assert!(configs.len() >= 7, "expected the shipped scenes");
    let (seed, count) = (env_or("FUZZ_SEED", SEED), env_or("FUZZ_MUTANTS", MUTANTS as u64) as usize);
    let all = mutants(&configs, seed, count);
    let dir = tempfile::tempdir().unwrap();
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let stats = Stats::default();
    let t0 = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..threads() {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(m) = all.get(i) else { break };
                if let Err(e) = try_mutant(m, dir.path(), &format!("mutant-{i}"), &stats).map(|_| ()) {
                    failures.lock().unwrap().push(format!(
                        "mutant {i} of {} ({:?}): {e}\n--- mutant ---\n{}",
                        m.config.display(),
                        m.edits,
                        m.text
                    ));
                }
            });
        }
    });
    let slowest = stats.slowest.lock().unwrap().clone();
    println!(
        "{} mutants (seed {seed}) of {} scenes in {:.1} s on {} threads: eval exit statuses {:?}, {} runs; slowest process {:.2} s, {}",
        all.len(),
        configs.len(),
        t0.elapsed().as_secs_f64(),
        threads(),
        stats.by_code.lock().unwrap(),
        stats.runs.load(Ordering::Relaxed),
        slowest.0,
        slowest.1
    );
    let failures = failures.into_inner().unwrap();
    assert!(failures.is_empty(), "{} defects:\n{}", failures.len(), failures.join("\n\n"));
}

/// `tests/fuzz_corpus.txt`: one regression case a line,
/// `CONFIG | FIELD PATH | NEW VALUE or "delete" | eval or run | EXPECTED EXIT STATUS`
/// (`run` is `run --max-iters 30`, after the eval).
#[test]
fn the_regression_corpus_is_refused_or_accepted_as_recorded() {
    let corpus = std::fs::read_to_string("tests/fuzz_corpus.txt").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut n = 0;
    for (k, case) in corpus.lines().enumerate() {
        let case = case.trim();
        if case.is_empty() || case.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = case.split('|').map(str::trim).collect();
        assert_eq!(f.len(), 5, "corpus line {}: {case}", k + 1);
        let (config, path, value, command, want) = (f[0], f[1], f[2], f[3], f[4].parse::<i32>().unwrap());
        assert!(command == "eval" || command == "run", "corpus line {}: {command}", k + 1);
        let text = std::fs::read_to_string(config).unwrap();
        let mut lines = parse_lines(&text);
        // A field the file does not set is added at the top of its table.
        let i = match lines.iter().position(|l| l.key.is_some() && l.path() == path) {
            Some(i) => i,
            None => {
                let (table, key) = path.rsplit_once('.').unwrap_or(("", path));
                let h = lines
                    .iter()
                    .position(|l| l.key.is_none() && l.table == table && l.text.trim_start().starts_with('['))
                    .unwrap_or_else(|| panic!("corpus line {}: no table [{table}] in {config}", k + 1));
                let text = format!("{key} = 0");
                lines.insert(
                    h + 1,
                    Line {
                        text,
                        table: table.into(),
                        key: Some(key.into()),
                        value: Some((key.len() + 3, key.len() + 4)),
                    },
                );
                h + 1
            }
        };
        let l = lines[i].clone();
        if value == "delete" {
            lines.remove(i);
        } else {
            let (a, b) = l.value.unwrap();
            lines[i].text = format!("{}{value}{}", &l.text[..a], &l.text[b..]);
        }
        let m = Mutant {
            config: config.into(),
            text: lines.iter().map(|l| l.text.as_str()).collect::<Vec<_>>().join("\n") + "\n",
            edits: vec![Edit {
                line: i + 1,
                kind: if value == "delete" { "line deleted".into() } else { format!("value → {value}") },
                table: l.table.clone(),
                key: l.key,
            }],
            run: command == "run",
        };
        let tag = format!("case-{}", k + 1);
        let (eval, run) = try_mutant(&m, dir.path(), &tag, &Stats::default())
            .unwrap_or_else(|e| panic!("corpus line {} ({case}): {e}", k + 1));
        let (code, stderr) = match command {
            "eval" => (eval, format!("{tag}.stderr")),
            _ => (run, format!("{tag}.run.stderr")),
        };
        let stderr = std::fs::read_to_string(dir.path().join(stderr)).unwrap();
        assert_eq!(code, Some(want), "corpus line {} ({case}): stderr {stderr}", k + 1);
        n += 1;
    }
    assert!(n >= 6, "the corpus holds the six defects of issue 14 at least");
}

#[test]
fn the_line_parser_finds_table_paths_and_values() {
    let lines = parse_lines(
        "name = \"x\"\n[lattice]\nrings = 3   # c\n[[lattice.density]]\nr = 1\n[[lattice.density]]\ns = \"a#b\" # c\n",
    );
    let paths: Vec<String> = lines.iter().filter(|l| l.key.is_some()).map(Line::path).collect();
    assert_eq!(paths, ["name", "lattice.rings", "lattice.density[0].r", "lattice.density[1].s"]);
    let l = &lines[2];
    let (a, b) = l.value.unwrap();
    assert_eq!(&l.text[a..b], "3");
    let l = &lines[6];
    let (a, b) = l.value.unwrap();
    assert_eq!(&l.text[a..b], "\"a#b\"");
}

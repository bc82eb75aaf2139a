"""The manual pages of ``python3 -m footfall``: what ``COMMAND --help`` prints.

They follow the C command's pages (clients/cli/help/), with what differs
here: walk and query run on a farm (``--server``), or by the C ``footfall``
command when this machine has one.
"""

_FARM = """\
  --server ENDPOINT      the broker (e.g. tcp://farm:5555)
  --timeout S            wait S seconds for each attempt (default 10)
  --retries N            try N more times, with the same job id (default 2);
                         then exit 69 (unavailable)
  --curve                CURVE to a broker run with --curve (docs/security.md);
                         needs --cert and --server-key
  --cert FILE            this client's certificate, with its secret key
                         (footfall keygen NAME writes NAME and NAME_secret)
  --server-key FILE      the broker's public certificate
"""

PAGES = {}

PAGES["footfall"] = """\
footfall (Python) - walk animation over arbitrary terrain

Usage: python3 -m footfall COMMAND [OPTIONS]

The footfall command for machines without the C build: it talks to a
Footfall farm (--server ENDPOINT, a footfall-broker or `footfall serve`),
and the farm gives the same bytes the C command writes in-process. walk
and query without --server run the C `footfall` command when this machine
has one ($FOOTFALL_BIN, footfall on PATH, or the repository's build/bin);
so do the commands this one does not have (terrain, serve, keygen).

Commands:
  walk              generate a walk and write it (JSON, MEL, .anim, CSV, SVG)
  query             answer snap / next / normal queries, one JSON line each
  rig template      print a working rig (biped, quadruped, hexapod, spider)
  upload            put a terrain in a farm's store (--server)
  status            what a farm is doing (--server)
  batch             many walks on a farm, resumable (--server)
  help COMMAND      the manual page of a command
  --version         the version

Exit codes (the C command's):
  0   success (warnings may have been printed on stderr)
  64  usage error: unknown option, missing or malformed argument
  65  bad data: an input was read but is invalid (its message says where)
  66  an input file could not be opened or read
  69  the farm could not be reached (--server): no reply in time; or no
      --server and no C footfall command to run instead
  70  internal error
  73  an output file could not be written
  75  the farm is busy or stopping: try again later

Run 'python3 -m footfall COMMAND --help' for a command's options. The
formats are documented in docs/ (terrain-format.md, rig-format.md,
walk-format.md, query-format.md, output-formats.md), the Python package in
docs/clients/python.md.
"""

PAGES["walk"] = """\
footfall walk - generate a walk over a terrain

Usage: python3 -m footfall walk --terrain T --rig R --server ENDPOINT
                                [OPTIONS] [-o OUT]

Snaps the rig's feet to the terrain, then steps: each step moves one gait
group (one foot of a biped, three legs of a tripod hexapod), the body
carried along. In the natural style (the default) each foot lands as a
sole fitted to the ground, rolls from heel to ball, and swings on a
designed curve checked clear of the ground as it plays back; in the thesis
style each foot is keyed at lift, mid-swing and landing. A step that finds
no foothold ends the walk early with a warning naming the step and the
foot. The walk is made on the farm: the terrain is read here, and uploaded
only when the farm's store lacks it. Without --server, the C footfall
command makes it in-process, when there is one.

Inputs:
  --terrain T            a terrain file, ASCII or binary (footfall terrain)
  --rig R                a rig file (docs/rig-format.md), or a template name:
                         biped, quadruped, hexapod, spider
  --max-points N         refuse terrains of more than N samples (50000000)

Timing:
  --steps N              group moves to make (default 8; odd counts are
                         honoured); with --path, the most to make (10000)
  --frames-per-step F    frames from lift to landing (default 12)
  --start-frame S        the first frame (default 1)
  --fps X                frames per second, for the output, 1 to 1000 (default 24)

Steps:
  --step-length L        how far a foot travels each time it steps
                         (default: the rig's)
  --step-height H        how high a swing rises at mid-step (default: the rig's)
  --slope-adapt K        shorten a step by K times its gradient, at most by
                         half (default 0: off)

Style (docs/how-walks-are-made.md):
  --style S              natural or thesis (default: the rig's "style",
                         natural unless the rig says thesis). natural:
                         soles fitted to the ground, a rolling stance (heel
                         strike, foot flat, heel-off), designed swings
                         checked as played back, turns that never cross the
                         feet; thesis: the 2005 tool's walk, a foot a point,
                         three keys a swing
  --key-tolerance M      (natural) the most the keys, played back linearly,
                         may stray from the designed motion, in the walk's
                         units (default 0.001: 1 mm for the templates; and
                         0.25 degrees of rotation); 0 keys every frame the
                         feet move; 0 to 1000

Direction:
  --turn DEG             turn the heading by DEG degrees each step (positive:
                         anticlockwise seen from above)
  --path WAYPOINTS.json  follow a polyline: [[x,y,z], ...] or
                         {"waypoints": [[x,y,z], ...]}
  --max-turn DEG         with --path, the most the heading turns a step (30)

Placement (one rig serves a whole crowd):
  --at X,Y,Z             put the rig's body pivot here; the rig moves with it
  --facing X,Y,Z         turn the rig to face this way
  --up X,Y,Z             ... with this up (a spider on a wall: the wall's normal)

On a farm:
""" + _FARM + """
Output:
  --format F             json (default), mel, anim, csv, svg, usda, gltf,
                         glb; by default chosen from OUT's extension when it
                         is one of these (walk.usda), or .usd (usda); json
                         without one (stdout, walk). Any other (walk.ma,
                         walk.txt) is refused without --format
  -o, --output OUT       write here (default: stdout); files are written
                         whole or not at all
  --strict               exit 65 when the walk has warnings

Example:
  python3 -m footfall walk --server tcp://farm:5555 --terrain hills.ffb \\
      --rig biped --steps 12 -o walk.mel
"""

PAGES["query"] = """\
footfall query - batched terrain queries, one JSON line each

Usage: python3 -m footfall query --terrain T --server ENDPOINT
                                 [--input Q.jsonl] [-o OUT]

Reads one query a line (from --input, or stdin) and writes one answer a
line, in order, as the C command does. Every answer names the sample: its
index in the terrain file, its point and its normal, together. Without
--server, the C footfall command answers them, when there is one.

Queries:
  {"op":"snap","p":[x,y,z]}
      the sample nearest p, however far away p is
  {"op":"next","from":[x,y,z],"dir":[x,y,z],"length":L}
      the next foothold (optionally "reach" and "max_angle")
  {"op":"normal","p":[x,y,z]}
      a smoothed normal at p (the nearest sample's index and point)

Answers:
  {"index":i,"point":[x,y,z],"normal":[x,y,z]}
  {"error":"line N: what was wrong","code":"bad_request"}
      codes: bad_request, no_foothold, too_large

Options:
  --terrain T        a terrain file, ASCII or binary
  --input Q.jsonl    the queries (default: stdin)
  -o, --output OUT   the answers (default: stdout)
  --max-points N     refuse terrains of more than N samples (50000000)
  --server ENDPOINT  answer on a Footfall farm; queries go in batches of up
                     to 10000 (one at a time when stdin is a pipe or terminal)
  --timeout S        wait S seconds for each attempt (default 10)
  --retries N        try N more times before exit 69 (default 2)
  --curve            CURVE to a broker run with --curve (docs/security.md);
                     needs --cert and --server-key
  --cert FILE        this client's certificate, with its secret key
                     (footfall keygen NAME writes NAME and NAME_secret)
  --server-key FILE  the broker's public certificate

A bad line gets an error answer and the batch goes on; the exit code is
65 when any line failed. Blank lines are skipped; a line may hold at most
65536 bytes. (A line that is not JSON at all is described in Python's
words, not jansson's.)
"""

PAGES["upload"] = """\
footfall upload - put a terrain in a farm's store

Usage: python3 -m footfall upload TERRAIN --server ENDPOINT [--timeout S]
                                  [--retries N]

Reads the terrain (either format), computes its content id, asks the farm's
store whether it holds it, and uploads its canonical binary form in chunks
only when it does not. Prints the id, the file and what happened. The store
is shared by every client of the farm: once one artist has uploaded a
terrain, nobody uploads it again. The broker checks that the bytes hash to
the id before it keeps them.

Options:
""" + _FARM

PAGES["status"] = """\
footfall status - what a farm is doing

Usage: python3 -m footfall status --server ENDPOINT [--json] [--timeout S]
                                  [--retries N]

Prints the broker (version, uptime, store), the jobs (queued, running, done,
failed, requeued after a worker was lost, refused as busy), the cache-affinity
hit rate, every worker process (threads, connections, busy, jobs done, cache
use and the terrains it holds) and every client with work queued or running.
--json prints the broker's status reply as JSON (proto/PROTOCOL.md §4.5).

Options:
  --json                 the reply as JSON
""" + _FARM

PAGES["batch"] = """\
footfall batch - many walks on a farm

Usage: python3 -m footfall batch JOBS.jsonl --server ENDPOINT -o DIR
                                 [--in-flight N] [--timeout S] [--retries N]

One walk job a line, a JSON object:
  {"terrain": "hills.ffb", "rig": "biped", "out": "a.mel", "steps": 12}
  terrain    a terrain file (uploaded once if the farm lacks it)
  rig        a rig file, or a template name (biped, quadruped, ...)
             (relative paths are the jobs file's directory's; from
             stdin, the current directory's)
  out        the output's file name in DIR (default JOB.FORMAT)
  format     json, mel, anim, csv, svg, usda, gltf, glb (default: from
             out's extension, .usd giving usda; else json)
  job        a job id (default: derived from the line, so a run again
             asks for the same job)
  and the walk's parameters: steps, step_length, step_height,
  frames_per_step, start_frame, fps, turn, max_turn, slope_adapt,
  at, facing, up ([x, y, z]), path ([[x, y, z], ...]), style
  ("natural" or "thesis"; default: the rig's), key_tolerance (default
  0.001), as footfall walk's options of those names

Up to --in-flight jobs (default 16) are on the farm at once; a progress
bar is drawn on stderr when it is a terminal. A job with no reply in
--timeout seconds (default 10) is sent again with the same id, at most
--retries more times (default 2); one the farm is too busy for waits and
goes again. The jobs in flight share one clock: when the broker has
answered nothing at all for --timeout x attempts, the batch says so once,
fails every job not done and exits 69 after the summary.

A line that cannot be run (not JSON, a bad key, a terrain or rig file
missing or unreadable) fails alone, its reason in the summary; the other
lines run. Outputs are written whole (beside, then renamed), and each
one's making is recorded in DIR/.footfall-batch.jsonl, a line a written
output: {"out", "request" (the job's canonical form: its keys sorted, the
rig as a hash), "terrain" (its id), "engine" (the farm's version)}.
Running the batch again skips a job only when its output is there and its
record is this job, terrain and engine; a changed line is made again.
A summary ends the run, ^C (SIGINT) too: then the jobs not done fail as
such and the exit code is 130; else it is 69 when the broker fell silent,
65 when any job failed.

A farm run with CURVE (footfall-broker --curve) takes --curve --cert FILE
--server-key FILE: this client's certificate (with its secret key) and the
broker's public one (docs/security.md).
"""

PAGES["rig"] = """\
footfall rig - character rigs

Usage: python3 -m footfall rig template KIND [--scale S] [-o OUT]

A rig (docs/rig-format.md) names the body and its pivot, the rig's forward
and up, every foot with its rest position and gait group, the order the
groups step in, the step length and height, the body mode, and how its
walks are made: the style, the sole and the least step width.
"""

PAGES["rig template"] = """\
footfall rig template - print a working rig

Usage: python3 -m footfall rig template KIND [--scale S] [-o OUT]

Kinds, sized in metres (Y up, facing +Z):
  biped       hips 1 m up, two feet, upright body
  quadruped   about 1 m long, a lateral-sequence walk, body aligned to the
              ground
  hexapod     about 0.3 m across, alternating tripods, aligned body
  spider      about 0.3 m across, eight legs in alternating tetrapods,
              aligned body (walls and ceilings)

Each declares an upper body its natural walks key: the biped's pelvis, chest,
head and arms, the quadruped's pelvis, head, shoulders and tail, the hexapod's
and the spider's head, and a knee pole target per foot, named as the Maya
tool's Character Setup names its locators (biped_body_ffPelvis, L_foot_ffPole;
docs/rig-format.md, "The templates").

The same bytes as the C command's `footfall rig template`.

Options:
  --scale S          multiply every size by S (default 1)
  -o, --output OUT   write here (default: stdout)
"""

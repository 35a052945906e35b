"""The hostile scenario corpus of the README's "Reliability" table (python3, no dependencies).

  python3 tests/hostile-corpus/corpus.py target/release/seepdem      # from the repository root

Writes each malformed or absurd variant of base.toml into a temporary folder, runs `check` and `run` on it under a
4 GB address-space limit and a 30 s timeout, and prints one line per command: the exit status and the first line
of the message. Every line must say rc=2 (a clear scenario error) except the valid controls (title-long,
coupled-ok, unicode-title), which say rc=0; a panic, a signal or a timeout is a defect.
"""
import re,subprocess,os,sys,json,shutil
EXE=os.path.abspath(sys.argv[1])
here=os.path.dirname(os.path.abspath(__file__))
base=open(os.path.join(here,'base.toml')).read()
def sub(a,b): 
    assert a in base, a
    return base.replace(a,b,1)
cases={
 'diam-nan': sub('diameter = [3e-4, 4.8e-4]','diameter = [nan, nan]'),
 'diam-inf': sub('diameter = [3e-4, 4.8e-4]','diameter = [1e-3, inf]'),
 'diam-big': sub('diameter = [3e-4, 4.8e-4]','diameter = [0.02, 0.03]'),
 'diam-tiny': sub('diameter = [3e-4, 4.8e-4]','diameter = [1e-300, 1e-300]'),
 'box-huge': sub('box_max = [0.01, 0.01]','box_max = [1000.0, 1000.0]'),
 'porosity-nan': sub('porosity = 0.16','porosity = nan'),
 'gravity-huge': sub('seed = 1','seed = 1\ngravity = [0.0, -1e300]'),
 'gravity-nan': sub('seed = 1','seed = 1\ngravity = [0.0, nan]'),
 'no-stage': base.split('[[stage]]')[0]+'[output]\nevery = 50\n',
 'cycles-neg': sub('cycles = 200','cycles = -5'),
 'density-inf': sub('density = 2000.0','density = inf'),
 'emod-nan': sub('emod = 1e8','emod = nan'),
 'fric-nan': sub('fric = 0.5','fric = nan'),
 'seed-neg': sub('seed = 1','seed = -1'),
 'every-0': sub('every = 50','every = 0'),
 'dt-fixed-big': sub('[[stage]]','[timestep]\nmode = "fixed"\ndt = 1e-4\n[[stage]]'),
 'servo-huge': sub('cycles = 200','cycles = 200\nservo = { stress = [1e300, 1e300] }'),
 'servo-nan': sub('cycles = 200','cycles = 200\nservo = { stress = [nan, 1e5] }'),
 'exc-huge': sub('cycles = 200','cycles = 200\nexcavate = { center = [0.005, 0.005], radius = 1e9 }'),
 'exc-nan': sub('cycles = 200','cycles = 200\nexcavate = { center = [nan, nan], radius = 1e-3 }'),
 'damping-nan': sub('[[stage]]','[damping]\nlocal = nan\n[[stage]]'),
 'lattice-zero': base.replace('''[particles.random]
box_min = [0.0, 0.0]
box_max = [0.01, 0.01]
diameter = [3e-4, 4.8e-4]
porosity = 0.16''','''[particles.lattice]
counts = [0, 10]
spacing = 1e-3
radius = 4e-4'''),
 'lattice-wrap': base.replace('''[particles.random]
box_min = [0.0, 0.0]
box_max = [0.01, 0.01]
diameter = [3e-4, 4.8e-4]
porosity = 0.16''','''[particles.lattice]
counts = [4294967296, 4294967296]
spacing = 1e-3
radius = 4e-4'''),
 'lattice-huge': base.replace('''[particles.random]
box_min = [0.0, 0.0]
box_max = [0.01, 0.01]
diameter = [3e-4, 4.8e-4]
porosity = 0.16''','''[particles.lattice]
counts = [1000000, 1000000]
spacing = 1e-3
radius = 4e-4'''),
 'jitter-nan': base.replace('''[particles.random]
box_min = [0.0, 0.0]
box_max = [0.01, 0.01]
diameter = [3e-4, 4.8e-4]
porosity = 0.16''','''[particles.lattice]
counts = [4, 4]
spacing = 1e-3
radius = 4e-4
jitter = nan'''),
 'title-long': sub('title = "hostile base"','title = "'+'x'*100000+'"'),
 'empty': '',
 'binary': '\x00\x01\x02garbage',
}

fluid_tail = """[fluid]
start_stage = "s"
mode = "steady"
n_cycle = 50
time_scale = 1.0
storage = 1e-4
initial_head = 0.0
beta = 5.0
void_fraction = { model = "circle", radius = 0.001 }
force = { model = "seepage" }
mesh = { kind = "square-tunnel", center = [0.005, 0.005], half_width = 0.005, r0 = 0.001, n_r = 4, n_theta = 16 }
monitor = [[0.003, 0.005]]
[fluid.boundary]
left = { head = 1.0 }
right = { head = 1.0 }
top = { head = 1.0 }
bottom = { head = 1.0 }
tunnel = { head = 0.0 }
"""
cbase = base.replace('cycles = 200', 'cycles = 200\nexcavate = { center = [0.005, 0.005], radius = 0.001 }') + fluid_tail
def csub(a,b):
    assert a in cbase, a
    return cbase.replace(a,b,1)
cases.update({
 'coupled-ok': cbase,
 'head-nan': csub('left = { head = 1.0 }','left = { head = nan }'),
 'head-inf': csub('left = { head = 1.0 }','left = { head = inf }'),
 'monitor-nan': csub('monitor = [[0.003, 0.005]]','monitor = [[nan, 0.005]]'),
 'monitor-out': csub('monitor = [[0.003, 0.005]]','monitor = [[5.0, 5.0]]'),
 'monitor-hole': csub('monitor = [[0.003, 0.005]]','monitor = [[0.005, 0.005]]'),
 'ncycle-0': csub('n_cycle = 50','n_cycle = 0'),
 'storage-inf': csub('storage = 1e-4','storage = inf'),
 'timescale-nan': csub('time_scale = 1.0','time_scale = nan'),
 'beta-nan': csub('beta = 5.0','beta = nan'),
 'circle-huge': csub('radius = 0.001 }','radius = 1e300 }'),
 'mesh-huge': csub('n_r = 4, n_theta = 16','n_r = 100000, n_theta = 100000'),
 'mesh-zero': csub('n_r = 4, n_theta = 16','n_r = 0, n_theta = 16'),
 'mesh-hole-off': csub('center = [0.005, 0.005], half_width','center = [0.004, 0.005], half_width'),
 'start-stage-missing': csub('start_stage = "s"','start_stage = "nope"'),
 'patch-missing': csub('tunnel = { head = 0.0 }\n',''),
 'patch-extra': cbase + 'front = { head = 1.0 }\n',
 'backend-bad': csub('mode = "steady"','mode = "steady"\nbackend = "fluent"'),
 'porosity-neg': sub('porosity = 0.16','porosity = -0.1'),
 'box-inverted': sub('box_max = [0.01, 0.01]','box_max = [-0.01, 0.01]'),
 'dimension-4': sub('dimension = 2','dimension = 4'),
 'dimension-3-2dvec': sub('dimension = 2','dimension = 3'),
 'contact-unknown': sub('model = "linear"','model = "hertzian"'),
 'kratio-neg': sub('kratio = 1.5','kratio = -1.5'),
 'emod-huge': sub('emod = 1e8','emod = 1e300'),
 'wallvel-huge': sub('cycles = 200','cycles = 200\nwall_velocity = { xmin = [1e300, 0.0] }').replace('[contact]','[walls]\n[contact]'),
 'servo-neg': sub('cycles = 200','cycles = 200\nservo = { stress = [-1e5, 1e5], vmax = 0.5 }').replace('[contact]','[walls]\n[contact]'),
 'servo-vmax-0': sub('cycles = 200','cycles = 200\nservo = { stress = [1e5, 1e5], vmax = 0.0 }').replace('[contact]','[walls]\n[contact]'),
 'bond-gap-nan': sub('cycles = 200','cycles = 200\ninstall_bonds = { gap = nan }'),
 'start-from-missing': 'title = "x"\ndimension = 2\nstart_from = "nowhere/checkpoint.bin"\n[contact]\nmodel = "linear"\nemod = 1e8\nkratio = 1.5\nfric = 0.5\n[[stage]]\nname = "s"\ncycles = 10\n',
 'start-from-garbage': 'title = "x"\ndimension = 2\nstart_from = "base.toml"\n[contact]\nmodel = "linear"\nemod = 1e8\nkratio = 1.5\nfric = 0.5\n[[stage]]\nname = "s"\ncycles = 10\n',
 'support-nan': csub('[fluid]','[support]\ntrigger_cracks = 5\npressure = nan\n[fluid]'),
 'stage-dup-names': sub('[output]','[[stage]]\nname = "s"\ncycles = 10\n[output]'),
 'unicode-title': sub('title = "hostile base"','title = "\u00e9\u6f22\U0001F600"'),
 'deep-nesting': base + '[x]\n' + 'a = ' + '['*200 + ']'*200 + '\n',
 'dup-key': sub('seed = 1','seed = 1\nseed = 2'),
})

import tempfile
work=tempfile.mkdtemp()
os.chdir(work)
shutil.copy(os.path.join(here,'base.toml'),'base.toml')
os.makedirs('c',exist_ok=True)
res={}
for k,v in cases.items():
    p=f'c/{k}.toml'; open(p,'w').write(v)
    for cmd in (['check',p],['run',p,'--out',f'o/{k}','--quiet','--threads','1']):
        try:
            r=subprocess.run(['bash','-c','ulimit -v 4000000; exec "$@"','x',os.path.abspath(EXE)]+cmd,capture_output=True,text=True,timeout=30)
            rc=r.returncode; msg=(r.stderr.strip().splitlines() or [''])[0][:150]
        except subprocess.TimeoutExpired:
            rc='TIMEOUT'; msg=''
        print(f'{k:15s} {cmd[0]:5s} rc={rc} {msg}')

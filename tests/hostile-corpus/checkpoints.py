"""The damaged-checkpoint campaign of the README's "Reliability" table (python3, no dependencies).

  python3 tests/hostile-corpus/checkpoints.py target/release/seepdem      # from the repository root

Runs base.toml to cycle 100 with a checkpoint, then resumes 340 damaged copies of it (300 single-bit flips, 20
cuts, 10 garbage files, 10 eight-byte overwrites, seeded) and prints how they ended: {(exit status, panicked,
names the file): count}. Every one must be (1, False, True).
"""
import subprocess,os,random,shutil,sys
exe=os.path.abspath(sys.argv[1])
here=os.path.dirname(os.path.abspath(__file__))
import tempfile
os.chdir(tempfile.mkdtemp())
shutil.copy(os.path.join(here,'base.toml'),'base.toml')
os.makedirs('ck',exist_ok=True)
subprocess.run([exe,'run','base.toml','--out','ck/good','--quiet','--threads','1','--stop-at','100'],check=True)
b=open('ck/good/checkpoint.bin','rb').read(); n=len(b)
rng=random.Random(20261217)
variants=[]
for k in range(300):
    p=rng.randrange(n); x=bytearray(b); x[p]^=1<<rng.randrange(8); variants.append((f'bit {p}',bytes(x)))
for k in range(20):
    c=rng.randrange(n); variants.append((f'cut {c}',b[:c]))
for k in range(10):
    variants.append(('garbage',bytes(rng.randrange(256) for _ in range(rng.randrange(1,5000)))))
for k in range(10):
    p=rng.randrange(21,n-8); x=bytearray(b); x[p:p+8]=os.urandom(8); variants.append((f'8 bytes at {p}',bytes(x)))
res={}
for what,x in variants:
    d='ck/bad'; shutil.rmtree(d,ignore_errors=True); os.makedirs(d)
    for f in ['scenario.toml','timeseries.csv']: shutil.copy('ck/good/'+f,d)
    open(d+'/checkpoint.bin','wb').write(x)
    r=subprocess.run([exe,'resume',d,'--quiet','--threads','1'],capture_output=True,text=True,timeout=60)
    key=(r.returncode,'panicked' in r.stderr,'checkpoint.bin' in r.stderr)
    res[key]=res.get(key,0)+1
print(len(variants),res)

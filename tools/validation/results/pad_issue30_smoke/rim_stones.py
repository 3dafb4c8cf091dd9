import h5py, numpy as np, sys
for fn in sys.argv[1:]:
    f=h5py.File(fn,'r')
    c=f['connectivity/max_load']; a=c['body_a'][:]; b=c['body_b'][:]; F=c['force_magnitude'][:]; P=c['point'][:]; Fv=c['force'][:]
    g=f['particles/max_load/group'][:]; X=f['particles/max_load/position'][:]
    pad=X[g==2]
    sl = (b<0)&(g[a]==1)
    # sleeper walls: find which negative id is the sleeper: contacts at z near pad top
    ztop = pad[:,2].max() if len(pad) else None
    print(fn, 'pad y %.4f..%.4f x %.4f..%.4f top z %s'%(pad[:,1].min(),pad[:,1].max(),pad[:,0].min(),pad[:,0].max(), ztop) if len(pad) else fn)
    for k in np.where(sl)[0]:
        if F[k] > 200:
            print('  stone %d wall %d  %.0f N (z %.0f N) at %s, stone centre %s'%(a[k],b[k],F[k],Fv[k][2],np.round(P[k],4),np.round(X[a[k]],4)))

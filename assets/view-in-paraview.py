# seepdem: a ParaView view of one run's VTK series. seepdem copies this file into every run folder as
# OUT/view-in-paraview.py; it opens the series in OUT/vtk (particles.pvd, bonds.pvd, cracks.pvd and, with a fluid,
# fluid.pvd), OUT being the folder this file is in, or the run folder given as the first argument.
#
#   pvpython OUT/view-in-paraview.py [OUT]                     a window on the run (needs a display); close it to exit
#   paraview --script=OUT/view-in-paraview.py                  the same pipeline in the ParaView GUI, with its time controls
#   pvpython OUT/view-in-paraview.py [OUT] --check             loads every series without rendering and prints one line per
#                                                      series: time steps, points and cells of the last one, arrays
#   pvpython OUT/view-in-paraview.py [OUT] --screenshot F.png  renders the last time step offscreen into F.png
#                                                      [--size 1200x1000]; needs a display with Debian's ParaView,
#                                                      e.g. xvfb-run -a -s '-screen 0 1600x1200x24' pvpython ...
#
# The view: 2D (camera looking down -z, parallel projection), the last time step. Particles as Point Gaussian
# discs of their radius coloured by damage (broken over installed bonds, 0..1, viridis); fluid cells by head_m
# (viridis, bar in m) behind them; cracks as points by type (1 tensile, 2 shear); bonds loaded but hidden (the
# eye icon in the GUI shows them); the time (s) in the upper left corner. paraview.simple only; ParaView 5.11.
#
# Exit status: 0 done; 2 no vtk folder, no series in it, or bad arguments; 3 this ParaView cannot render here.

import os
import sys

# A run folder on sys.path (Python puts this file's folder there) could hold a file that shadows a ParaView
# module (a user's own paraview.py): take the folder off before importing ParaView.
try:
    _HERE = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
except NameError:
    pass

SERIES = ("fluid", "bonds", "particles", "cracks")  # drawing order, back to front


class RunError(Exception):
    def __init__(self, message, code):
        Exception.__init__(self, message)
        self.code = code


def script_path():
    try:
        return os.path.abspath(__file__)
    except NameError:  # exec'd without __file__
        return os.path.abspath(sys.argv[0]) if sys.argv and sys.argv[0] else None


def standalone():
    """Run as `pvpython this-file ...` (argv[0] is this file); not inside the GUI."""
    import paraview

    if getattr(paraview, "fromGUI", False):
        return False
    me = script_path()
    return bool(me and sys.argv and sys.argv[0] and os.path.abspath(sys.argv[0]) == me)


def parse_args(argv):
    """The command line (argparse: a wrong option is one line and exit status 2)."""
    import argparse

    def png(value):
        if not value.lower().endswith(".png"):
            raise argparse.ArgumentTypeError("the file name must end in .png, got %s" % value)
        return value

    def size(value):
        try:
            w, h = (int(x) for x in value.lower().split("x"))
        except ValueError:
            raise argparse.ArgumentTypeError("expected WIDTHxHEIGHT in pixels, e.g. 1200x1000, got %r" % value)
        if w < 16 or h < 16:
            raise argparse.ArgumentTypeError("%r: at least 16x16 pixels" % value)
        return (w, h)

    p = argparse.ArgumentParser(
        prog="view-in-paraview.py",
        description="Open a seepdem run's VTK series in ParaView. RUN_FOLDER defaults to the folder of this "
        "script; its series are in RUN_FOLDER/vtk. In the GUI: paraview --script=RUN_FOLDER/view-in-paraview.py",
    )
    p.add_argument("run", nargs="?", default=None, metavar="RUN_FOLDER", help="the run folder (or its vtk folder)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="load every series without drawing; one line each")
    mode.add_argument("--screenshot", type=png, metavar="FILE.png", help="draw the last time step into FILE.png")
    p.add_argument("--size", type=size, default=(1200, 1000), metavar="WxH", help="picture size (default 1200x1000)")
    a = p.parse_args(argv)
    return {"run": a.run, "check": a.check, "screenshot": a.screenshot, "size": a.size}


def vtk_folder(run):
    """The folder holding the .pvd files: RUN/vtk, or RUN itself when it holds them."""
    if run is None:
        me = script_path()
        if me is None:
            raise RunError("cannot tell where this script is: give the run folder as the first argument", 2)
        run = os.path.dirname(me)
    run = os.path.abspath(run)
    if not os.path.isdir(run):
        raise RunError("%s: no such folder (give a seepdem run folder)" % run, 2)
    vtk = os.path.join(run, "vtk")
    if not os.path.isdir(vtk):
        if any(os.path.isfile(os.path.join(run, s + ".pvd")) for s in SERIES):
            return run
        raise RunError(
            "%s: no vtk folder; this is not a seepdem run folder, or the run wrote no VTK output "
            "(output.vtk_every in the scenario)" % run,
            2,
        )
    if not any(os.path.isfile(os.path.join(vtk, s + ".pvd")) for s in SERIES):
        raise RunError("%s: no .pvd series in it (%s)" % (vtk, ", ".join(s + ".pvd" for s in SERIES)), 2)
    return vtk


def open_series(vtk):
    """PVDReader per series that exists, in SERIES order: {name: reader}."""
    from paraview import simple

    readers = {}
    for name in SERIES:
        path = os.path.join(vtk, name + ".pvd")
        if os.path.isfile(path):
            r = simple.PVDReader(registrationName=name + ".pvd", FileName=path)
            r.UpdatePipelineInformation()
            readers[name] = r
    return readers


def times_of(reader):
    t = reader.TimestepValues
    if t is None:
        return []
    try:
        return list(t)
    except TypeError:  # a single time step comes back as a number
        return [t]


def check(readers):
    """One line per series: time steps, last time, points/cells at the last step, array names."""
    for name in ("particles", "bonds", "cracks", "fluid"):
        if name not in readers:
            continue
        r = readers[name]
        t = times_of(r)
        if t:
            r.UpdatePipeline(t[-1])
        else:
            r.UpdatePipeline()
        info = r.GetDataInformation()
        # the arrays of the last step's data (a series' first file may have fewer: the fluid force comes with
        # the coupling)
        pa = list(r.PointData.keys())
        ca = list(r.CellData.keys())
        last = ("%.6e s" % t[-1]) if t else "-"
        print(
            "%s: %d time steps, last t = %s, %d points, %d cells; point arrays [%s]; cell arrays [%s]"
            % (name, len(t), last, info.GetNumberOfPoints(), info.GetNumberOfCells(), ", ".join(pa), ", ".join(ca))
        )


def viridis(lut):
    if not lut.ApplyPreset("Viridis (matplotlib)", True):
        sys.stderr.write("view-in-paraview.py: no 'Viridis (matplotlib)' preset, default colours kept\n")


def scalar_bar(lut, view, title, corner):
    """A colour bar in a corner of its own (ParaView stacks every bar in the lower right otherwise)."""
    from paraview import simple

    bar = simple.GetScalarBar(lut, view)
    bar.WindowLocation = corner
    bar.Title = title
    bar.ComponentTitle = ""
    bar.Visibility = 1
    return bar


def build(readers, view):
    """Displays, colours, time annotation and the 2D camera; returns the last time (or None)."""
    from paraview import simple, servermanager

    # the scene's size, for the small z offsets that keep fluid behind and cracks in front of the discs
    lo, hi = None, None
    for r in readers.values():
        t = times_of(r)
        r.UpdatePipeline(t[-1] if t else 0.0)
        b = r.GetDataInformation().GetBounds()
        if b and b[0] <= b[1]:
            lo = [min(lo[k], b[2 * k]) if lo else b[2 * k] for k in range(3)]
            hi = [max(hi[k], b[2 * k + 1]) if hi else b[2 * k + 1] for k in range(3)]
    size = max(hi[0] - lo[0], hi[1] - lo[1]) if lo else 1.0
    dz = 1e-3 * (size if size > 0 else 1.0)
    # the last time step of all series, before Show (colour ranges are taken at the view's time)
    times = sorted(set(t for r in readers.values() for t in times_of(r)))
    last = times[-1] if times else None
    if last is not None:
        view.ViewTime = last

    if "fluid" in readers:
        d = simple.Show(readers["fluid"], view)
        d.SetRepresentationType("Surface")
        simple.ColorBy(d, ("CELLS", "head_m"))
        lut = simple.GetColorTransferFunction("head_m")
        viridis(lut)
        d.RescaleTransferFunctionToDataRange(False, True)
        scalar_bar(lut, view, "head (m)", "Upper Right Corner")
        d.Position = [0.0, 0.0, -dz]

    if "bonds" in readers:
        d = simple.Show(readers["bonds"], view)
        d.SetRepresentationType("Wireframe")
        simple.ColorBy(d, ("CELLS", "bond_normal_force_N"))
        lut = simple.GetColorTransferFunction("bond_normal_force_N")
        lut.ApplyPreset("Cool to Warm", True)
        d.RescaleTransferFunctionToDataRange(False, True)
        simple.GetScalarBar(lut, view).Title = "bond normal force (N)"
        simple.Hide(readers["bonds"], view)

    if "particles" in readers:
        d = simple.Show(readers["particles"], view)
        d.SetRepresentationType("Point Gaussian")
        d.ShaderPreset = "Plain circle"
        d.ScaleByArray = 1
        d.SetScaleArray = ["POINTS", "radius"]
        d.UseScaleFunction = 0  # the splat's radius is radius x GaussianRadius
        d.GaussianRadius = 1.0
        simple.ColorBy(d, ("POINTS", "damage"))
        lut = simple.GetColorTransferFunction("damage")
        lut.AutomaticRescaleRangeMode = "Never"  # damage is 0..1 at every step
        viridis(lut)
        lut.RescaleTransferFunction(0.0, 1.0)
        scalar_bar(lut, view, "damage (broken / installed bonds)", "Lower Right Corner")

    if "cracks" in readers:
        d = simple.Show(readers["cracks"], view)
        d.SetRepresentationType("Points")
        d.PointSize = 6.0
        d.RenderPointsAsSpheres = 1
        lut = simple.GetColorTransferFunction("type_1tensile_2shear")
        lut.AutomaticRescaleRangeMode = "Never"  # often no crack yet: no range to take
        lut.RescaleTransferFunction(1.0, 2.0)
        lut.InterpretValuesAsCategories = 1
        lut.Annotations = ["1", "tensile", "2", "shear"]
        lut.IndexedColors = [0.89, 0.10, 0.11, 0.12, 0.47, 0.71]
        d.ColorArrayName = ["POINTS", "type_1tensile_2shear"]  # (ColorBy would look for a range)
        d.LookupTable = lut
        scalar_bar(lut, view, "crack type", "Lower Left Corner")
        d.Position = [0.0, 0.0, dz]

    # the time in the upper left corner (ParaView 5.11 formats with {time}, older versions printf-style)
    first = next(iter(readers.values()))
    annot = simple.AnnotateTimeFilter(registrationName="time", Input=first)
    pm = servermanager.vtkSMProxyManager
    new_format = (pm.GetVersionMajor(), pm.GetVersionMinor()) >= (5, 11)
    annot.Format = "t = {time:.4e} s" if new_format else "t = %.4e s"
    a = simple.Show(annot, view)
    try:
        a.WindowLocation = "Upper Left Corner"
    except Exception:
        a.WindowLocation = "UpperLeftCorner"
    a.FontSize = 14

    # the time controls (GUI) on the same last step
    scene = simple.GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()
    if last is not None:
        scene.AnimationTime = last

    # 2D: looking down -z with y up, parallel projection
    view.InteractionMode = "2D"
    view.CameraParallelProjection = 1
    view.OrientationAxesVisibility = 0
    if lo:
        c = [(lo[k] + hi[k]) / 2.0 for k in range(3)]
        view.CameraFocalPoint = c
        view.CameraPosition = [c[0], c[1], c[2] + 10.0 * (size if size > 0 else 1.0)]
        view.CameraViewUp = [0.0, 1.0, 0.0]
    simple.ResetCamera(view)
    return last


def can_render(view):
    """Raise a RunError when this ParaView renders through X (GLX) and there is no display (it would crash)."""
    try:
        name = view.GetRenderWindow().GetClassName()
    except Exception:
        return  # a remote server renders; nothing to tell here
    if "XOpenGL" in name and not os.environ.get("DISPLAY"):
        raise RunError(
            "cannot render: this ParaView draws through X (%s) and DISPLAY is not set, so it has no offscreen "
            "rendering without an X server (pvpython --force-offscreen-rendering still needs one). Run it in a "
            "desktop session, over `ssh -X`, or under a virtual X server with a 24-bit screen: "
            "`xvfb-run -a -s '-screen 0 1600x1200x24' pvpython ...` (apt-get install xvfb); "
            "--check needs no display." % name,
            3,
        )


def main(argv, alone):
    from paraview import simple

    opts = parse_args(argv) if alone else {"run": None, "check": False, "screenshot": None, "size": (1200, 1000)}
    vtk = vtk_folder(opts["run"])
    readers = open_series(vtk)
    if opts["check"]:
        check(readers)
        return
    view = simple.GetActiveViewOrCreate("RenderView")
    if opts["screenshot"]:
        out = os.path.abspath(opts["screenshot"])
        if not os.path.isdir(os.path.dirname(out)):
            raise RunError("--screenshot %s: folder %s does not exist" % (out, os.path.dirname(out)), 2)
        can_render(view)
        try:
            view.GetRenderWindow().SetOffScreenRendering(1)  # no window flashing up on a desktop
        except Exception:
            pass
        view.ViewSize = list(opts["size"])
        build(readers, view)
        simple.Render(view)
        simple.SaveScreenshot(out, view, ImageResolution=list(opts["size"]))
        print("wrote %s" % out)
        return
    if alone:
        can_render(view)
    build(readers, view)
    simple.Render(view)
    if alone:
        simple.Interact(view)


def run():
    alone = standalone()
    try:
        main(sys.argv[1:] if alone else [], alone)
    except RunError as e:
        sys.stderr.write("view-in-paraview.py: %s\n" % e)
        if alone:
            sys.exit(e.code)


run()

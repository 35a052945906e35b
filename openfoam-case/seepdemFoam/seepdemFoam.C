/*---------------------------------------------------------------------------*\
Application
    seepdemFoam

Description
    The persistent seepage solver of seepdem (Debian's OpenFOAM v1912).

    Transient Darcy flow, implicit Euler:   Ss ddt(h) = laplacian(K, h) + q
    Steady Darcy flow (dt = 0):                     0 = laplacian(K, h) + q

    h: hydraulic head [m]; K: hydraulic conductivity per cell [m/s];
    Ss: specific storage per cell [1/m]; q: volumetric source per cell [1/s].

    The solver stays running for the whole coupled run. Every coupling
    interval the coupler sends K, Ss, q, the head h and the boundary
    condition of every patch (fixed head, or fixed Darcy flux into the
    domain); the solver does one solve of 1 + nNonOrthogonalCorrectors
    linear solves (as laplacianFoam's non-orthogonal loop), and replies with
    h, grad(h) (Gauss, from system/fvSchemes), the Darcy velocity
    U = -K grad(h) and the outflow through every patch.

    Schemes and linear solver come from system/fvSchemes and
    system/fvSolution (solver entry "h", and SIMPLE/nNonOrthogonalCorrectors)
    as the coupler writes them: the same set as its `restart` backend.

    Exchange (openfoam-case/README.md has the byte-level description):
      -exchange files   inputs in <case>/exchange/ (K Ss q h, then request),
                        outputs in <case>/reply/ (h gradh U, then done);
                        the request is awaited with inotify.
      -exchange socket  -socket <path>: connect to the coupler's Unix domain
                        socket; messages of protocol.H.

    Usage: seepdemFoam -case <dir> -exchange files|socket [-socket <path>]

\*---------------------------------------------------------------------------*/

#include "fvCFD.H"
#include "fixedValueFvPatchFields.H"
#include "fixedGradientFvPatchFields.H"
#include "zeroGradientFvPatchFields.H"
#include "emptyFvPatch.H"
#include "IFstream.H"
#include "OFstream.H"
#include "OSspecific.H"

#include "protocol.H"

#include <cerrno>
#include <chrono>
#include <cstring>
#include <poll.h>
#include <sys/inotify.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

using namespace Foam;

namespace
{

// A request, whichever way it came.
struct Request
{
    bool shutdown = false;
    uint64_t step = 0;
    scalar dt = 0;
    List<uint32_t> bcKind;   // per non-empty patch
    List<scalar> bcValue;
};

// ---- socket helpers --------------------------------------------------------

void readExact(int fd, void* buf, size_t n)
{
    char* p = static_cast<char*>(buf);
    while (n > 0)
    {
        ssize_t r = ::read(fd, p, n);
        if (r == 0)
        {
            Info<< "seepdemFoam: the coupler closed the socket; exiting" << endl;
            ::exit(0);
        }
        if (r < 0)
        {
            if (errno == EINTR) continue;
            FatalErrorInFunction << "socket read: " << std::strerror(errno) << exit(FatalError);
        }
        p += r;
        n -= size_t(r);
    }
}

void writeExact(int fd, const void* buf, size_t n)
{
    const char* p = static_cast<const char*>(buf);
    while (n > 0)
    {
        ssize_t r = ::write(fd, p, n);
        if (r < 0)
        {
            if (errno == EINTR) continue;
            FatalErrorInFunction << "socket write: " << std::strerror(errno) << exit(FatalError);
        }
        p += r;
        n -= size_t(r);
    }
}

seepdem::Header header(uint32_t kind, uint64_t step, uint64_t nCells, uint64_t nArrays, uint32_t nPatches, double dt)
{
    seepdem::Header h;
    h.magic = seepdem::magic;
    h.version = seepdem::version;
    h.kind = kind;
    h.nPatches = nPatches;
    h.step = step;
    h.nCells = nCells;
    h.nArrays = nArrays;
    h.dt = dt;
    return h;
}

// ---- files helpers ---------------------------------------------------------

// Atomic text write: <path>.tmp, then rename.
void writeAtomic(const fileName& path, const std::string& text)
{
    const fileName tmp(path + ".tmp");
    {
        OFstream os(tmp);
        os.stdStream() << text;
    }
    if (!Foam::mv(tmp, path))
    {
        FatalErrorInFunction << "cannot rename " << tmp << " to " << path << exit(FatalError);
    }
}

// Atomic field write in the case's writeFormat: <path>.tmp, then rename.
template<class Field>
void writeField(const Field& f, const fileName& path)
{
    const fileName tmp(path + ".tmp");
    {
        OFstream os(tmp, f.time().writeFormat());
        f.writeHeader(os);
        f.writeData(os);
        IOobject::writeEndDivider(os);
    }
    if (!Foam::mv(tmp, path))
    {
        FatalErrorInFunction << "cannot rename " << tmp << " to " << path << exit(FatalError);
    }
}

} // namespace


int main(int argc, char *argv[])
{
    argList::addNote("seepdem's persistent Darcy seepage solver (driven by the seepdem coupler)");
    argList::noParallel();
    argList::addOption("exchange", "files|socket", "how the coupler drives the solver (default files)");
    argList::addOption("socket", "path", "the coupler's Unix domain socket (-exchange socket)");

    #include "setRootCase.H"
    #include "createTime.H"
    #include "createMesh.H"

    const word mode(args.getOrDefault<word>("exchange", "files"));
    if (mode != "files" && mode != "socket")
    {
        FatalErrorInFunction << "-exchange " << mode << ": expected files or socket" << exit(FatalError);
    }
    const uint32_t probe = 1;
    if (*reinterpret_cast<const unsigned char*>(&probe) != 1)
    {
        FatalErrorInFunction << "the exchange is little-endian; this machine is not" << exit(FatalError);
    }

    const label nCells = mesh.nCells();
    // the patches the coupler knows: every non-empty patch, in boundary order
    DynamicList<label> patchIds;
    forAll(mesh.boundary(), patchi)
    {
        if (!isA<emptyFvPatch>(mesh.boundary()[patchi]))
        {
            patchIds.append(patchi);
        }
    }
    const label nPatches = patchIds.size();

    const label nNonOrth =
        mesh.solutionDict().subOrEmptyDict("SIMPLE").getOrDefault<label>("nNonOrthogonalCorrectors", 0);

    volScalarField h
    (
        IOobject("h", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::NO_WRITE),
        mesh,
        dimensionedScalar("h", dimLength, 0),
        zeroGradientFvPatchScalarField::typeName
    );
    volScalarField K
    (
        IOobject("K", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::NO_WRITE),
        mesh,
        dimensionedScalar("K", dimVelocity, 1),
        zeroGradientFvPatchScalarField::typeName
    );
    volScalarField Ss
    (
        IOobject("Ss", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::NO_WRITE),
        mesh,
        dimensionedScalar("Ss", dimless/dimLength, 1),
        zeroGradientFvPatchScalarField::typeName
    );
    volScalarField q
    (
        IOobject("q", runTime.timeName(), mesh, IOobject::NO_READ, IOobject::NO_WRITE),
        mesh,
        dimensionedScalar("q", dimless/dimTime, 0),
        zeroGradientFvPatchScalarField::typeName
    );

    const fileName exchangeDir(runTime.path()/"exchange");
    const fileName replyDir(runTime.path()/"reply");

    // ---- connect / set up the watch, then say hello ----------------------------
    int sock = -1;
    int inotifyFd = -1;
    const pid_t parent = ::getppid();
    if (mode == "socket")
    {
        const fileName path(args.get<fileName>("socket"));
        sock = ::socket(AF_UNIX, SOCK_STREAM, 0);
        sockaddr_un addr;
        std::memset(&addr, 0, sizeof(addr));
        addr.sun_family = AF_UNIX;
        if (path.size() >= sizeof(addr.sun_path))
        {
            FatalErrorInFunction << "socket path too long: " << path << exit(FatalError);
        }
        std::strncpy(addr.sun_path, path.c_str(), sizeof(addr.sun_path) - 1);
        if (sock < 0 || ::connect(sock, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0)
        {
            FatalErrorInFunction << "cannot connect to " << path << ": " << std::strerror(errno) << exit(FatalError);
        }
        seepdem::Header hello = header(seepdem::HELLO, 0, nCells, 0, nPatches, 0);
        writeExact(sock, &hello, sizeof(hello));
    }
    else
    {
        mkDir(exchangeDir);
        mkDir(replyDir);
        inotifyFd = ::inotify_init1(IN_CLOEXEC);
        if (inotifyFd < 0 || ::inotify_add_watch(inotifyFd, exchangeDir.c_str(), IN_MOVED_TO | IN_CLOSE_WRITE) < 0)
        {
            FatalErrorInFunction << "inotify on " << exchangeDir << ": " << std::strerror(errno) << exit(FatalError);
        }
        std::ostringstream os;
        os << "step 0;\nstatus ready;\nnCells " << nCells << ";\nnPatches " << nPatches << ";\n";
        writeAtomic(replyDir/"done", os.str());
    }
    Info<< "seepdemFoam: " << nCells << " cells, " << nPatches << " patches, exchange " << mode
        << ", nNonOrthogonalCorrectors " << nNonOrth << nl << endl;

    uint64_t lastStep = 0;
    std::vector<double> buf;

    while (true)
    {
        const auto tWait = std::chrono::steady_clock::now();
        Request req;
        req.bcKind.setSize(nPatches);
        req.bcValue.setSize(nPatches);

        // ---- 1. the next request ------------------------------------------------
        if (mode == "socket")
        {
            seepdem::Header hd;
            readExact(sock, &hd, sizeof(hd));
            if (hd.magic != seepdem::magic || hd.version != seepdem::version)
            {
                FatalErrorInFunction << "bad message header (magic " << hd.magic << ", version " << hd.version
                    << ")" << exit(FatalError);
            }
            if (hd.kind == seepdem::SHUTDOWN)
            {
                req.shutdown = true;
            }
            else
            {
                if (hd.kind != seepdem::SOLVE || hd.nCells != uint64_t(nCells) || hd.nPatches != uint32_t(nPatches)
                 || hd.nArrays != 4)
                {
                    FatalErrorInFunction << "unexpected message: kind " << hd.kind << ", " << label(hd.nCells)
                        << " cells, " << label(hd.nPatches) << " patches, " << label(hd.nArrays)
                        << " arrays (expected SOLVE, " << nCells << ", " << nPatches << ", 4)" << exit(FatalError);
                }
                req.step = hd.step;
                req.dt = hd.dt;
                List<seepdem::PatchEntry> table(nPatches);
                readExact(sock, table.data(), nPatches*sizeof(seepdem::PatchEntry));
                forAll(table, i)
                {
                    req.bcKind[i] = table[i].kind;
                    req.bcValue[i] = table[i].value;
                }
                buf.resize(4*size_t(nCells));
                readExact(sock, buf.data(), buf.size()*sizeof(double));
                scalarField* dest[4] = {&K.primitiveFieldRef(), &Ss.primitiveFieldRef(), &q.primitiveFieldRef(), &h.primitiveFieldRef()};
                for (int a = 0; a < 4; a++)
                {
                    std::memcpy(dest[a]->data(), buf.data() + size_t(a)*nCells, nCells*sizeof(double));
                }
            }
        }
        else
        {
            const fileName reqFile(exchangeDir/"request");
            while (true)
            {
                if (isFile(reqFile))
                {
                    IFstream is(reqFile);
                    dictionary dict(is);
                    if (dict.getOrDefault<word>("command", "solve") == "shutdown")
                    {
                        req.shutdown = true;
                        break;
                    }
                    req.step = uint64_t(dict.get<label>("step"));
                    if (req.step > lastStep)
                    {
                        req.dt = dict.get<scalar>("dt");
                        const dictionary& bc = dict.subDict("boundary");
                        forAll(patchIds, i)
                        {
                            const word& name = mesh.boundary()[patchIds[i]].name();
                            const dictionary& p = bc.subDict(name);
                            const word type(p.get<word>("type"));
                            if (type == "fixedHead") req.bcKind[i] = 0;
                            else if (type == "fixedFlux") req.bcKind[i] = 1;
                            else
                            {
                                FatalIOErrorInFunction(p) << "boundary " << name << ": type " << type
                                    << " (expected fixedHead or fixedFlux)" << exit(FatalIOError);
                            }
                            req.bcValue[i] = p.get<scalar>("value");
                        }
                        break;
                    }
                }
                // wait for the next change in exchange/ (the coupler renames the request in)
                pollfd pfd{inotifyFd, POLLIN, 0};
                const int r = ::poll(&pfd, 1, 1000);
                if (r > 0)
                {
                    char events[4096];
                    (void)!::read(inotifyFd, events, sizeof(events));
                }
                else if (r == 0 && ::getppid() != parent)
                {
                    Info<< "seepdemFoam: the coupler is gone; exiting" << endl;
                    return 0;
                }
            }
            if (!req.shutdown)
            {
                volScalarField* dest[4] = {&K, &Ss, &q, &h};
                const char* names[4] = {"K", "Ss", "q", "h"};
                for (int a = 0; a < 4; a++)
                {
                    volScalarField in
                    (
                        IOobject(names[a], "exchange", mesh, IOobject::MUST_READ, IOobject::NO_WRITE, false),
                        mesh
                    );
                    dest[a]->primitiveFieldRef() = in.primitiveField();
                }
            }
        }

        if (req.shutdown)
        {
            Info<< "seepdemFoam: shutdown requested after step " << label(lastStep) << endl;
            break;
        }

        const auto tRead = std::chrono::steady_clock::now();

        // ---- 2. fields and boundary conditions -----------------------------------
        K.correctBoundaryConditions();
        Ss.correctBoundaryConditions();
        q.correctBoundaryConditions();
        forAll(patchIds, i)
        {
            const label patchi = patchIds[i];
            const fvPatch& p = mesh.boundary()[patchi];
            if (req.bcKind[i] == 0)
            {
                if (!isA<fixedValueFvPatchScalarField>(h.boundaryField()[patchi]))
                {
                    h.boundaryFieldRef().set(patchi, new fixedValueFvPatchScalarField(p, h));
                }
                h.boundaryFieldRef()[patchi] == req.bcValue[i];
            }
            else
            {
                if (!isA<fixedGradientFvPatchScalarField>(h.boundaryField()[patchi]))
                {
                    h.boundaryFieldRef().set(patchi, new fixedGradientFvPatchScalarField(p, h));
                }
                // inflow q_in = K dh/dn (outward normal), with the owner cell's K
                fixedGradientFvPatchScalarField& g =
                    refCast<fixedGradientFvPatchScalarField>(h.boundaryFieldRef()[patchi]);
                g.gradient() = req.bcValue[i]/K.boundaryField()[patchi].patchInternalField();
            }
        }
        h.correctBoundaryConditions();

        // ---- 3. solve ------------------------------------------------------------
        const bool transient = req.dt > 0;
        if (transient)
        {
            runTime.setDeltaT(req.dt, false);
        }
        ++runTime;
        // this step's old time level is the head just received
        h.oldTime();
        label nSolves = 0;
        for (label corr = 0; corr <= nNonOrth; corr++)
        {
            if (transient)
            {
                fvScalarMatrix hEqn(Ss()*fvm::ddt(h) - fvm::laplacian(K, h) == q);
                hEqn.solve();
            }
            else
            {
                fvScalarMatrix hEqn(-fvm::laplacian(K, h) == q);
                hEqn.solve();
            }
            nSolves++;
        }

        const auto tSolved = std::chrono::steady_clock::now();

        // ---- 4. outputs ----------------------------------------------------------
        volVectorField gradh(IOobject("gradh", "reply", mesh), fvc::grad(h));
        volVectorField U(IOobject("U", "reply", mesh), -K*gradh);
        U.dimensions().reset(dimVelocity);
        scalarList outflow(nPatches, scalar(0));
        forAll(patchIds, i)
        {
            const label patchi = patchIds[i];
            outflow[i] = -gSum
            (
                K.boundaryField()[patchi]*h.boundaryField()[patchi].snGrad()*mesh.magSf().boundaryField()[patchi]
            );
        }
        lastStep = req.step;
        const auto tOut = std::chrono::steady_clock::now();
        auto ms = [](std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b)
        {
            return 1e-3*std::chrono::duration_cast<std::chrono::microseconds>(b - a).count();
        };
        Info<< "Step " << label(req.step) << (transient ? " transient dt = " : " steady") << (transient ? req.dt : 0)
            << ", time " << runTime.timeName() << ", " << nSolves << " linear solves, h min/max "
            << gMin(h.primitiveField()) << " / " << gMax(h.primitiveField()) << "; wall ms: wait+read "
            << ms(tWait, tRead) << ", solve " << ms(tRead, tSolved) << ", grad/U/outflow " << ms(tSolved, tOut);
        if (mode == "socket") Info<< endl;

        if (mode == "socket")
        {
            seepdem::Header rh = header(seepdem::RESULT, req.step, nCells, 7, nPatches, req.dt);
            buf.resize(7*size_t(nCells) + nPatches);
            double* b = buf.data();
            forAll(h, c)
            {
                b[c] = h[c];
                b[nCells + c] = gradh[c].x();
                b[2*nCells + c] = gradh[c].y();
                b[3*nCells + c] = gradh[c].z();
                b[4*nCells + c] = U[c].x();
                b[5*nCells + c] = U[c].y();
                b[6*nCells + c] = U[c].z();
            }
            forAll(outflow, i) b[7*nCells + i] = outflow[i];
            writeExact(sock, &rh, sizeof(rh));
            writeExact(sock, buf.data(), buf.size()*sizeof(double));
        }
        else
        {
            // regIOobject::write() would go to the time directory: stream each field to
            // reply/<name>.tmp, then rename it in
            writeField(h, replyDir/"h");
            writeField(gradh, replyDir/"gradh");
            writeField(U, replyDir/"U");
            std::ostringstream os;
            os.precision(17);
            os << "step " << req.step << ";\nstatus ok;\nlinearSolves " << nSolves << ";\n";
            forAll(patchIds, i)
            {
                os << "outflow " << mesh.boundary()[patchIds[i]].name() << " " << outflow[i] << ";\n";
            }
            Info<< ", write " << ms(tOut, std::chrono::steady_clock::now()) << endl;
            writeAtomic(replyDir/"done", os.str());
        }
    }

    if (sock >= 0) ::close(sock);
    if (inotifyFd >= 0) ::close(inotifyFd);
    Info<< "End" << endl;
    return 0;
}

"""Closed-form estimates set beside the runs in docs/reproduction.md (python3, no dependencies).

Kirsch's elastic stresses around a circular opening in a plate under far-field σx (horizontal) and σy (vertical),
compression positive (Jaeger, Cook & Zimmerman, Fundamentals of Rock Mechanics, 4th ed., §8.4), against a
Mohr–Coulomb strength σ1 ≥ UCS + Nφ σ3 with Nφ = (1 + sin φ)/(1 − sin φ); the hydrostatic elastic–plastic radius
(Salencon 1969; Hoek & Brown 1980, with zero support pressure); the seepage force on a disc under the 25 m head.
"""
import math

UCS = 4.27e6  # Pa, seepdem's calibration of Table 1 (docs/calibration.md)


def kirsch(sx, sy, r_over_a, theta):
    """σr, σθ, τrθ at r/a and θ (from +x) for far-field σx, σy (compression positive)."""
    p, q = 0.5 * (sx + sy), 0.5 * (sx - sy)
    k = 1.0 / r_over_a**2
    c2, s2 = math.cos(2 * theta), math.sin(2 * theta)
    sr = p * (1 - k) + q * (1 - 4 * k + 3 * k * k) * c2
    st = p * (1 + k) - q * (1 + 3 * k * k) * c2
    tr = -q * (1 + 2 * k - 3 * k * k) * s2
    return sr, st, tr


def overstressed_extent(sx, sy, phi_deg, ucs=UCS):
    """Largest r/a where the elastic state exceeds Mohr–Coulomb, and the angle (deg from +x) where it does."""
    nphi = (1 + math.sin(math.radians(phi_deg))) / (1 - math.sin(math.radians(phi_deg)))
    best = (1.0, None)
    for it in range(0, 91):
        th = math.radians(it)
        r = 1.0
        while r < 5.0:
            sr, st, tr = kirsch(sx, sy, r, th)
            c, rad = 0.5 * (sr + st), math.hypot(0.5 * (sr - st), tr)
            s1, s3 = c + rad, c - rad
            if s1 < ucs + nphi * s3:
                break
            r += 0.001
        if r > best[0]:
            best = (r, it)
    return best


def plastic_radius(p, phi_deg, ucs=UCS):
    """Hydrostatic Mohr–Coulomb elastic–plastic radius over a (no support pressure)."""
    nphi = (1 + math.sin(math.radians(phi_deg))) / (1 - math.sin(math.radians(phi_deg)))
    return (2 * (p * (nphi - 1) + ucs) / ((nphi + 1) * ucs)) ** (1 / (nphi - 1))


if __name__ == "__main__":
    print("hoop stress at the wall (MPa): sidewalls (θ = 0) and crown (θ = 90°)")
    for sx, sy in [(3, 3), (1.5, 3), (1, 3)]:
        print(f"  σx={sx} σy={sy}: {kirsch(sx*1e6, sy*1e6, 1, 0)[1]/1e6:.2f}, {kirsch(sx*1e6, sy*1e6, 1, math.pi/2)[1]/1e6:.2f}")
    print("elastically overstressed zone (Mohr–Coulomb, UCS 4.27 MPa): r/R0 and its angle")
    for sx, sy in [(3, 3), (1.5, 3), (1, 3)]:
        for phi in (20, 30):
            r, a = overstressed_extent(sx * 1e6, sy * 1e6, phi)
            print(f"  σx={sx} σy={sy} φ={phi}°: {r:.3f} at {a}°")
    for phi in (20, 30):
        print(f"hydrostatic 3 MPa, φ={phi}°: plastic radius {plastic_radius(3e6, phi):.3f} R0")
    # seepage force on a Table 1 disc at the wall under the 25 m head (steady, logarithmic profile)
    rho_g, H, R0 = 9810.0, 25.0, 0.01
    Re = 0.1 / math.sqrt(math.pi)  # the square's equal-area radius
    grad = H / (R0 * math.log(Re / R0))
    for d, eps in [(0.4e-3, 0.16), (2.0e-3, 0.16)]:
        f = rho_g * grad * math.pi * (d / 2) ** 2 / (1 - eps)
        bond = 6e6 * 2 * 0.15e-3 * d / 0.4e-3
        print(f"disc d={d*1e3:.1f} mm: seepage force {f:.2f} N/m against a bond's tensile capacity ~{bond:.0f} N/m ({100*f/bond:.2f} %)")

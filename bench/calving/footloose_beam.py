"""The footloose prediction for scenes/footloose_tongue_2d.toml (docs/calving.md): an elastic plane-stress beam
on the water's (Winkler) foundation, E I w'''' + rho_w g w = q, free at both ends, the tongue's thickness h
and, over the front's foot (length f), the foot's thickness h_f and its load q = rho_i g (h - h_f) -
rho_w g (draft - h_f) (the ice above the foot that is missing, less its buoyancy). Solved by finite differences
(energy form, 2000 intervals, plain Python); prints the flexural length l, s* = pi / (2 sqrt 2) l, s* + f / 2
and where the bending stress 6 |M| / h^2 peaks behind the foot and in it.

Usage: python3 bench/calving/footloose_beam.py"""
import math

E, RHO_W, RHO_I, G = 1.0e9, 1027.0, 910.0, 9.81
ROW = 5.0 * math.sqrt(3.0) / 2.0       # the triangular lattice's row spacing (m)
H, H_FOOT, F, L = 12 * ROW, 9 * ROW, 50.0, 1000.0


def solve(n=2000):
    ds = L / n
    s = [i * ds for i in range(n + 1)]  # distance from the front
    thick = [H_FOOT if x < F else H for x in s]
    ei = [E * t ** 3 / 12.0 for t in thick]
    draft = RHO_I / RHO_W * H
    q = [RHO_I * G * (H - H_FOOT) - RHO_W * G * (draft - H_FOOT) if x < F else 0.0 for x in s]
    # The banded (half-width 2) symmetric system of the discrete energy: sum EI/2 (w'')^2 + k/2 w^2 - q w.
    band = [[0.0] * 5 for _ in s]
    c = (1.0 / ds ** 2, -2.0 / ds ** 2, 1.0 / ds ** 2)
    for i in range(1, n):
        for a in range(3):
            for b in range(3):
                band[i - 1 + a][b - a + 2] += ei[i] * ds * c[a] * c[b]
    for i in range(n + 1):
        band[i][2] += RHO_W * G * ds
    rhs = [qi * ds for qi in q]
    for i in range(n + 1):  # Gaussian elimination within the band (the matrix is positive definite)
        for r in range(i + 1, min(i + 3, n + 1)):
            factor = band[r][i - r + 2] / band[i][2]
            for col in range(i, min(i + 3, n + 1)):
                band[r][col - r + 2] -= factor * band[i][col - i + 2]
            rhs[r] -= factor * rhs[i]
    w = [0.0] * (n + 1)
    for i in range(n, -1, -1):
        w[i] = (rhs[i] - sum(band[i][col - i + 2] * w[col] for col in range(i + 1, min(i + 3, n + 1)))) / band[i][2]
    stress = [0.0] + [6.0 * abs(ei[i] * (w[i + 1] - 2 * w[i] + w[i - 1]) / ds ** 2) / thick[i] ** 2
                      for i in range(1, n)] + [0.0]
    return s, stress


def main():
    ell = (E * H ** 3 / (12.0 * RHO_W * G)) ** 0.25
    s_star = math.pi / (2.0 * math.sqrt(2.0)) * ell
    s, stress = solve()
    behind = max((i for i in range(len(s)) if s[i] >= F), key=lambda i: stress[i])
    foot = max((i for i in range(len(s)) if s[i] < F), key=lambda i: stress[i])
    print("h = %.2f m, foot %.2f m thick and %.0f m long; l = %.1f m, s* = %.1f m, s* + f/2 = %.1f m"
          % (H, H_FOOT, F, ell, s_star, s_star + F / 2))
    print("bending stress peaks %.1f m from the front (%.3g Pa); in the foot %.3g Pa at %.1f m"
          % (s[behind], stress[behind], stress[foot], s[foot]))


if __name__ == "__main__":
    main()

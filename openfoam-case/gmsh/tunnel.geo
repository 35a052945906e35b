// seepdem: the study's square with a central tunnel, for gmsh + gmshToFoam (openfoam-case/README.md).
// Half-width a = 10 m, tunnel radius r0 = 1 m, one layer of unit thickness (z from 0 to 1).
// Patches: tunnel, left, right, top, bottom (the names seepdem's square-tunnel mesh uses) and
// frontAndBack (set it to `empty` after gmshToFoam).
//   gmsh -3 -format msh22 tunnel.geo -o tunnel.msh
a = 10; r0 = 1;
lc_t = 0.08;   // element size at the tunnel wall (m)
lc_o = 0.8;    // at the outer sides
Point(1) = {0, 0, 0};
Point(2) = {r0, 0, 0, lc_t};
Point(3) = {0, r0, 0, lc_t};
Point(4) = {-r0, 0, 0, lc_t};
Point(5) = {0, -r0, 0, lc_t};
Circle(1) = {2, 1, 3};
Circle(2) = {3, 1, 4};
Circle(3) = {4, 1, 5};
Circle(4) = {5, 1, 2};
Point(6) = {-a, -a, 0, lc_o};
Point(7) = {a, -a, 0, lc_o};
Point(8) = {a, a, 0, lc_o};
Point(9) = {-a, a, 0, lc_o};
Line(5) = {6, 7};
Line(6) = {7, 8};
Line(7) = {8, 9};
Line(8) = {9, 6};
Curve Loop(1) = {5, 6, 7, 8};
Curve Loop(2) = {1, 2, 3, 4};
Plane Surface(1) = {1, 2};
Recombine Surface{1};
// out[0]: the front surface, out[1]: the volume, then one surface per boundary curve, in order
out[] = Extrude {0, 0, 1} { Surface{1}; Layers{1}; Recombine; };
Physical Surface("bottom") = {out[2]};
Physical Surface("right") = {out[3]};
Physical Surface("top") = {out[4]};
Physical Surface("left") = {out[5]};
Physical Surface("tunnel") = {out[6], out[7], out[8], out[9]};
Physical Surface("frontAndBack") = {1, out[0]};
Physical Volume("domain") = {out[1]};

// A 1 m square, meshed coarsely and extruded along z by 0.1 m, in the ways the reader refuses.
// Switches (gmsh -setnumber NAME VALUE): quads (recombine the surface mesh), layers (the number
// of cell layers), recombine (prisms/hexahedra; 0: the extrusion is split into tetrahedra),
// tilt (the x offset of the extrusion vector: a slanted extrusion).
DefineConstant[ quads = 1, layers = 1, recombine = 1, tilt = 0 ];
h = 0.5;
Point(1) = {0, 0, 0, h}; Point(2) = {1, 0, 0, h}; Point(3) = {1, 1, 0, h}; Point(4) = {0, 1, 0, h};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4};
Plane Surface(1) = {1};
Transfinite Surface{1};
If (quads)
  Recombine Surface{1};
EndIf
If (recombine)
  out[] = Extrude {tilt, 0, 0.1} { Surface{1}; Layers{layers}; Recombine; };
Else
  out[] = Extrude {tilt, 0, 0.1} { Surface{1}; Layers{layers}; };
EndIf
Physical Surface("frontAndBack") = {1, out[0]};
Physical Surface("sides") = {out[2], out[3], out[4], out[5]};
Physical Volume("block") = {out[1]};

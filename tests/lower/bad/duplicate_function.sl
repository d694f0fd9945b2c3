float g(float x) { return x; }
float g(float x) { return 2 * x; }
color f() { return color(g(L.x)); }

float a(float x) { return b(x) + 1; }
float b(float x) { return a(x * 0.5); }
color f() { return color(a(L.x)); }

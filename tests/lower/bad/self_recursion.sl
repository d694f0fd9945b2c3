float fact(float n) { if (n <= 1) return 1; return n * fact(n - 1); }
color f() { return color(fact(3)); }

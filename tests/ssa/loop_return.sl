// A return inside an unrolled loop guards every later iteration.
color loop_return()
{
    float acc = 0;
    for (float i = 0; i < 3; i += 1) {
        acc += L.x;
        if (acc > 1) return color(acc);
    }
    return color(0, 0, acc);
}

// Helpers are inlined at each call, with their own early return.
float clamp01(float x)
{
    if (x < 0) return 0;
    return min(x, 1);
}

color inline()
{
    return color(clamp01(dot(N, L)), clamp01(L.x), 0);
}

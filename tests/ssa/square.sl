// x * x of one value becomes a tight square; shared subexpressions are computed once.
color square()
{
    float d = dot(N, L) * dot(N, L);
    float e = L.x * L.x;
    return color(d, e, d - e);
}

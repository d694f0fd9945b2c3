color f()
{
    vector v = N;
    v.xy = 1;
    return color(v.x);
}

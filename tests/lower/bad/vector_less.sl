color f()
{
    if (N < L) return color(1);
    return color(0);
}

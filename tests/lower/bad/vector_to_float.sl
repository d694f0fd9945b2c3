color f()
{
    float x = N;
    return color(x);
}

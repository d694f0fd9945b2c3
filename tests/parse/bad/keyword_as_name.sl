color f()
{
    float for = 1;
    return color(for);
}

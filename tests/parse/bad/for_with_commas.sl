color f()
{
    color c = 0;
    for (float i = 0, i < 4, i += 1)
        c += 0.25;
    return c;
}

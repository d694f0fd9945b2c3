color f()
{
    int i = 0;
    return color(i);
}

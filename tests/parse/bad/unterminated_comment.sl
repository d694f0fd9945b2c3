color f()
{
    return color(1); /* the end
}
